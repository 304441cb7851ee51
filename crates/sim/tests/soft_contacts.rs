//! MuJoCo's soft contacts on rapier (`ContactModel::MuJoCo`): a contact's reference acceleration
//! and regularizer are MuJoCo's own numbers for Pusher-v5's rows, a body pressed onto a plane
//! rests as deep as MuJoCo's regularized solution puts it, and what the model cannot take
//! (friction, free objects) is refused by name.

use std::path::Path;

use sacsim_sim::{
    BodyRef, ContactModel, EngineKind, ObjectInfo, PositionServo, RobotDescription, Shape,
    SimParameters, Simulation, SoftContacts, SoftLimit, StaticInfo, Surroundings, Transform,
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

/// The depth at which a 1 kg body on a slide, pressed on a plane by gravity through `rows`
/// contacts sharing its weight, rests in MuJoCo's regularized solution: `-k d(x) x = R m g /
/// rows`, `R = (1 - d) / d / m`, with MuJoCo's default `solref` and `solimp`.
fn rest_depth(rows: usize) -> f64 {
    let p = SoftLimit::default();
    let k0 = 1.0 / (p.dmax * p.dmax * p.timeconst * p.timeconst * p.dampratio * p.dampratio);
    let mut want = 1e-4;
    for _ in 0..200 {
        let d = p.impedance(want);
        want = (1.0 - d) * 9.81 / (rows as f64 * d * d * k0);
    }
    want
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
    let want = rest_depth(1);
    assert!(
        (depth - want).abs() < 0.01 * want,
        "the ball rests {depth} m deep, MuJoCo's solution {want} m"
    );
    assert!(sim.qd()[0].abs() < 1e-6, "still moving: {}", sim.qd()[0]);
    // The contact reported is the one acting, as deep as the ball sits (at the start of the
    // last step, which is this state at rest).
    let contacts = sim.contacts();
    assert_eq!(contacts.len(), 1, "{contacts:?}");
    assert!(
        (contacts[0].depth - depth).abs() < 1e-6,
        "{contacts:?}, the ball {depth} m deep"
    );
}

/// A 1 kg capsule (radius 5 cm, 40 cm between its caps' centres) lying along y on a vertical
/// slide, its caps touching a frictionless plane.
fn rod_on_a_slide() -> RobotDescription {
    let text = r#"<robot name="rod" xmlns:sacsim="urn:sacsim"><link name="base"/>
<link name="rod"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.01"/></inertial>
<collision><origin rpy="1.5707963267948966 0 0"/><geometry><capsule radius="0.05" length="0.4"/></geometry></collision><sacsim:friction value="0"/></link>
<joint name="lift" type="prismatic"><parent link="base"/><child link="rod"/><origin xyz="0 0 0.05"/><axis xyz="0 0 1"/><dynamics damping="5"/></joint>
</robot>"#;
    RobotDescription::from_str_with_base(text, "rod.urdf", Path::new(".")).unwrap()
}

/// A capsule lying on a plane touches it at both caps, as MuJoCo's plane-capsule collider has it
/// (parry3d alone gives one point): two contacts, 40 cm apart, sharing the weight, so the rod
/// rests half as deep as the ball of the same mass (`-k d(x) x = R m g / 2`).
#[test]
fn a_capsule_lying_on_a_plane_touches_it_at_both_caps() {
    let mut sim = Simulation::with_surroundings(rod_on_a_slide(), soft_ground(), params()).unwrap();
    for _ in 0..300 {
        sim.step(&[0.0]).unwrap();
    }
    let contacts = sim.contacts();
    assert_eq!(contacts.len(), 2, "{contacts:?}");
    let mut ys: Vec<f64> = contacts.iter().map(|c| c.point[1]).collect();
    ys.sort_by(f64::total_cmp);
    assert!(
        (ys[0] + 0.2).abs() < 1e-5 && (ys[1] - 0.2).abs() < 1e-5,
        "{contacts:?}"
    );
    let depth = -sim.q()[0];
    let want = rest_depth(2);
    assert!(
        (depth - want).abs() < 0.01 * want,
        "the rod rests {depth} m deep, MuJoCo's solution {want} m"
    );
    for c in &contacts {
        assert!(
            (c.depth - depth).abs() < 1e-6,
            "{c:?}, the rod {depth} m deep"
        );
    }
}

/// The contacts reported are the pairs within the margin at the start of the last step, as
/// MuJoCo's `data.contact` lists them after `mj_step` (Pusher-v5's recorded `contact` flags are
/// those, within its 4 mm pair margin), or after a state is set, that state's: a ball 3 mm above
/// the plane is in contact within a 4 mm margin and not within 2 mm, and one set 10 cm up not.
#[test]
fn contacts_are_the_pairs_within_the_margin_at_the_start_of_the_step_or_the_state_set() {
    let with_margin = |margin: f64| {
        let surroundings = Surroundings {
            contacts: ContactModel::MuJoCo(SoftContacts {
                margin,
                ..SoftContacts::default()
            }),
            ..soft_ground()
        };
        let mut sim =
            Simulation::with_surroundings(ball_on_a_slide(), surroundings, params()).unwrap();
        sim.set_state(&[0.003], &[0.0]).unwrap();
        let set = sim.contacts();
        sim.step(&[0.0]).unwrap();
        // The state set is the step's start, so both report the same.
        assert_eq!(set, sim.contacts());
        sim.set_state(&[0.1], &[0.0]).unwrap();
        assert!(sim.contacts().is_empty(), "10 cm up: {:?}", sim.contacts());
        set
    };
    let near = with_margin(0.004);
    assert_eq!(near.len(), 1, "{near:?}");
    let c = near[0];
    assert!((c.depth + 0.003).abs() < 1e-6, "{c:?}");
    // The point is on the first body, the normal from it towards the second.
    let ball = c.bodies.iter().position(|b| *b == BodyRef::Link(1));
    let plane = c.bodies.iter().position(|b| *b == BodyRef::Static(0));
    assert!(ball.is_some() && plane.is_some(), "{c:?}");
    let up = if ball == Some(0) { -1.0 } else { 1.0 };
    assert!((c.normal[2] - up).abs() < 1e-6, "{c:?}");
    let z_on_first = if ball == Some(0) { 0.003 } else { 0.0 };
    assert!((c.point[2] - z_on_first).abs() < 1e-6, "{c:?}");
    assert!(with_margin(0.002).is_empty());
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
    // The free acceleration comes from the chain engine's model, which refuses a joint that
    // moves no mass: so do soft contacts, rather than push without it.

    let idle = RobotDescription::from_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/idle.urdf"),
    )
    .unwrap();
    let e = refused(idle, soft_ground());
    assert!(
        e.contains("soft contacts") && e.contains("joint name=\"spin\""),
        "{e}"
    );
    // A position servo is not in that free acceleration either.
    let mut sim =
        Simulation::with_surroundings(ball_on_a_slide(), soft_ground(), params()).unwrap();
    let servo = PositionServo {
        stiffness: 100.0,
        damping: 10.0,
        max_force: f64::INFINITY,
    };
    let e = sim
        .set_position_servo(0, Some(servo))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("soft contacts") && e.contains("position servo"),
        "{e}"
    );
    sim.set_position_servo(0, None).unwrap();
}
