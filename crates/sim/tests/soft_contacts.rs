//! MuJoCo's soft contacts on rapier (`ContactModel::MuJoCo`): a contact's reference acceleration
//! and regularizer are MuJoCo's own numbers for Pusher-v5's rows, a body pressed onto a plane
//! rests as deep as MuJoCo's regularized solution puts it, and what the model cannot take
//! (friction, free objects) is refused by name.

use std::path::Path;

use sacsim_sim::{
    ContactModel, EngineKind, ObjectInfo, RobotDescription, Shape, SimParameters, Simulation,
    SoftContacts, SoftLimit, StaticInfo, Surroundings, Transform,
};

/// Two rows of MuJoCo 4.1.0's Pusher-v5 (recorded case 3, env step 13, physics step 0: `efc_pos`,
/// `efc_vel`, `efc_aref`, `efc_R` and the bodies' `body_invweight0`), with the model's margins
/// (2 mm per geom, 4 mm per pair) and MuJoCo's default `solref` and `solimp`.
#[test]
fn a_contacts_reference_and_regularizer_are_mujocos() {
    let soft = SoftContacts {
        margin: 0.004,
        ..SoftContacts::default()
    };
    let (object, wrist) = (1.0 / 7.853981633974484e-06, 0.7502106844267028);
    // The wrist's capsule 1 cm into the object, closing at 1 m/s.
    let (aref, r) = soft.reference(
        -0.010108521077008213,
        -1.0452546584307612,
        object + wrist,
        0.01,
    );
    assert!((aref - 147.1544931953649).abs() < 1e-9 * 147.0, "{aref}");
    assert!((r - 6701.3002465368845).abs() < 1e-9 * 6701.0, "{r}");
    // A finger 1.6 mm above the table, inside the margin.
    let (aref, r) = soft.reference(0.00164646269154985, -0.2508883945051069, wrist, 0.01);
    assert!((aref - 32.60282391751165).abs() < 1e-9 * 32.6, "{aref}");
    assert!((r - 0.03948477286456334).abs() < 1e-9 * 0.04, "{r}");
    // MuJoCo's `refsafe`: a time constant shorter than two steps is taken as two steps.
    let quick = SoftContacts {
        parameters: SoftLimit {
            timeconst: 0.001,
            ..SoftLimit::default()
        },
        ..soft
    };
    assert_eq!(
        quick.reference(-0.01, -1.0, 1.0, 0.01),
        soft.reference(-0.01, -1.0, 1.0, 0.01)
    );
}

/// A 1 kg ball on a vertical slide, its sphere touching a frictionless plane.
fn ball_on_a_slide() -> RobotDescription {
    let text = r#"<robot name="ball" xmlns:sacsim="urn:sacsim"><link name="base"/>
<link name="ball"><inertial><mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
<collision><geometry><sphere radius="0.05"/></geometry></collision><sacsim:friction value="0"/></link>
<joint name="lift" type="prismatic"><parent link="base"/><child link="ball"/><origin xyz="0 0 0.05"/><axis xyz="0 0 1"/><dynamics damping="5"/></joint>
</robot>"#;
    RobotDescription::from_str_with_base(text, "ball.urdf", Path::new(".")).unwrap()
}

fn ground(friction: f64) -> StaticInfo {
    StaticInfo {
        name: "ground".into(),
        shape: Shape::Plane,
        friction,
        pose: Transform::IDENTITY,
    }
}

fn soft_ground() -> Surroundings {
    Surroundings {
        statics: vec![ground(0.0)],
        contacts: ContactModel::MuJoCo(SoftContacts::default()),
        ..Default::default()
    }
}

fn params() -> SimParameters {
    SimParameters {
        dt: 0.01,
        substeps: 4,
        gravity: [0.0, 0.0, -9.81],
        engine: EngineKind::Rapier,
        ..SimParameters::default()
    }
}

/// At rest, MuJoCo's contact force balances the weight (`A f = -a0`) and solves the regularized
/// problem (`f = (aref - a0) / (A + R)`), so `-k d(x) x = R m g`: with `R = (1 - d) / d / m`
/// the ball sinks `x = (1 - d) g / (d^2 k0)`, with the impedance `d(x)` of that depth. Left
/// out, the free acceleration would put it ten times deeper (`R` is a tenth of `A`).
#[test]
fn a_ball_pressed_on_a_plane_rests_as_deep_as_mujocos_solution() {
    let mut sim =
        Simulation::with_surroundings(ball_on_a_slide(), soft_ground(), params()).unwrap();
    for _ in 0..300 {
        sim.step(&[0.0]).unwrap();
    }
    let depth = -sim.q()[0];
    let p = SoftLimit::default();
    let k0 = 1.0 / (p.dmax * p.dmax * p.timeconst * p.timeconst * p.dampratio * p.dampratio);
    let mut want = 1e-4;
    for _ in 0..200 {
        let d = p.impedance(want);
        want = (1.0 - d) * 9.81 / (d * d * k0);
    }
    assert!(
        (depth - want).abs() < 0.01 * want,
        "the ball rests {depth} m deep, MuJoCo's solution {want} m"
    );
    assert!(sim.qd()[0].abs() < 1e-6, "still moving: {}", sim.qd()[0]);
    // rapier's solver leaves the pair alone: its narrow phase still reports the contact.
    assert!(!sim.contacts().is_empty());
}

/// Soft contacts are frictionless and act on the robot's links and static scenery: friction
/// anywhere, or a free object, is refused, naming it.
#[test]
fn what_soft_contacts_cannot_take_is_refused_by_name() {
    let refused = |description: RobotDescription, surroundings: Surroundings| {
        match Simulation::with_surroundings(description, surroundings, params()) {
            Ok(_) => panic!("not refused"),
            Err(e) => e.to_string(),
        }
    };
    let e = refused(
        ball_on_a_slide(),
        Surroundings {
            statics: vec![ground(0.5)],
            ..soft_ground()
        },
    );
    assert!(
        e.contains("static 'ground'") && e.contains("frictionless"),
        "{e}"
    );
    let e = refused(
        ball_on_a_slide(),
        Surroundings {
            objects: vec![ObjectInfo {
                name: "puck".into(),
                shape: Shape::Sphere { radius: 0.05 },
                mass: 1.0,
                friction: 0.0,
                pose: Transform {
                    translation: [1.0, 0.0, 0.0],
                    rotation: [0.0, 0.0, 0.0, 1.0],
                },
            }],
            ..soft_ground()
        },
    );
    assert!(e.contains("object 'puck'") && e.contains("slide"), "{e}");
    let mut rough = ball_on_a_slide();
    rough.links[1].collisions[0].friction = 0.8;
    let e = refused(rough, soft_ground());
    assert!(
        e.contains("link 'ball'") && e.contains("frictionless"),
        "{e}"
    );
}
