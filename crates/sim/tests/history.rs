//! An engine's history beyond the state: a rapier world with contacts, saved and put back into a
//! fresh simulation, continues bit for bit where the state alone does not; a history from
//! another scene is not used, and bytes that do not decode are an error; `resume` uses a history
//! only in the state it was taken in.

use std::path::Path;

use sacsim_sim::{
    EngineHistory, EngineKind, ObjectInfo, RobotDescription, Shape, SimError, SimParameters,
    Simulation, StaticInfo, Surroundings, Transform,
};

/// A 1 kg ram with a 5 cm sphere on a slider along x, at z = 0.
const RAM: &str = r#"<robot name="ram"><link name="base"/>
<link name="ram"><inertial><mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
<collision><geometry><sphere radius="0.05"/></geometry></collision></link>
<joint name="slide" type="prismatic"><parent link="base"/><child link="ram"/><axis xyz="1 0 0"/><limit lower="-1" upper="2" effort="10" velocity="10"/></joint>
</robot>"#;

/// The ram pushes a 10 cm box across a floor under gravity, with friction: contacts with the
/// floor all along, with the ram from about step 20.
fn scene(box_mass: f64) -> Simulation {
    let robot = RobotDescription::from_str_with_base(RAM, "ram.urdf", Path::new(".")).unwrap();
    let surroundings = Surroundings {
        objects: vec![ObjectInfo {
            name: "box".into(),
            shape: Shape::Box {
                half_extents: [0.05; 3],
            },
            mass: box_mass,
            friction: 0.5,
            pose: Transform {
                translation: [0.3, 0.01, 0.0],
                rotation: [0.0, 0.0, 0.0, 1.0],
            },
        }],
        statics: vec![StaticInfo {
            name: "floor".into(),
            shape: Shape::Plane,
            friction: 0.5,
            pose: Transform {
                translation: [0.0, 0.0, -0.05],
                rotation: [0.0, 0.0, 0.0, 1.0],
            },
        }],
        ..Default::default()
    };
    let params = SimParameters {
        dt: 0.01,
        substeps: 4,
        gravity: [0.0, 0.0, -9.81],
        engine: EngineKind::Rapier,
        ..SimParameters::default()
    };
    let mut sim = Simulation::with_surroundings(robot, surroundings, params).unwrap();
    sim.set_state(&[0.0], &[1.0]).unwrap();
    sim
}

/// Every number the next step reads, as bits.
fn bits(sim: &Simulation) -> Vec<u64> {
    let s = sim.object_state(0).unwrap();
    sim.q()
        .iter()
        .chain(&sim.qd())
        .chain(&s.pose.translation)
        .chain(&s.pose.rotation)
        .chain(&s.linvel)
        .chain(&s.angvel)
        .map(|x| x.to_bits())
        .collect()
}

fn run(sim: &mut Simulation, steps: usize) -> Vec<Vec<u64>> {
    (0..steps)
        .map(|_| {
            sim.step(&[2.0]).unwrap();
            bits(sim)
        })
        .collect()
}

#[test]
fn a_restored_history_continues_bit_for_bit_where_the_state_alone_does_not() {
    let mut a = scene(0.5);
    run(&mut a, 40);
    assert!(
        !a.contacts().is_empty(),
        "the ram and the box should be touching"
    );
    let history = a.history().expect("a world with contacts has a history");
    // Through its saved form, as a checkpoint keeps it.
    let text = serde_json::to_string(&history).unwrap();
    let history: EngineHistory = serde_json::from_str(&text).unwrap();
    let state = a.object_state(0).unwrap();
    let (q, qd) = (a.q(), a.qd());

    let mut b = scene(0.5);
    run(&mut b, 7); // another past, to be replaced
    assert!(
        b.restore_history(&history).unwrap(),
        "the same scene's history"
    );
    assert_eq!(bits(&b), bits(&a), "the history carries the state");

    // The state alone, in a fresh simulation, as a restore without the history puts it.
    let mut c = scene(0.5);
    c.set_state(&q, &qd).unwrap();
    c.set_object_state(0, &state).unwrap();

    let after_a = run(&mut a, 100);
    assert_eq!(run(&mut b, 100), after_a, "restored from its history");
    assert_ne!(
        run(&mut c, 100),
        after_a,
        "the state alone should not continue bit for bit (else this test shows nothing)"
    );
}

#[test]
fn a_history_from_another_scene_is_not_used_and_bad_bytes_are_an_error() {
    let mut a = scene(0.5);
    run(&mut a, 30);
    let history = a.history().unwrap();
    let mut other = scene(0.7);
    run(&mut other, 3);
    let before = bits(&other);
    assert!(!other.restore_history(&history).unwrap());
    assert_eq!(bits(&other), before, "untouched");

    let cut =
        EngineHistory::from_bytes(history.as_bytes()[..history.as_bytes().len() / 2].to_vec());
    let err = other.restore_history(&cut).unwrap_err();
    assert!(matches!(err, SimError::BadHistory { .. }), "{err}");
    let err = other
        .restore_history(&EngineHistory::from_bytes(vec![1, 2, 3]))
        .unwrap_err();
    assert!(err.to_string().contains("fingerprint"), "{err}");
    assert_eq!(bits(&other), before, "untouched");
}

#[test]
fn nothing_that_can_touch_means_no_history() {
    let robot = RobotDescription::from_str_with_base(
        r#"<robot name="base"><link name="base"/></robot>"#,
        "base.urdf",
        Path::new("."),
    )
    .unwrap();
    let sim = Simulation::new(robot, SimParameters::default()).unwrap();
    assert!(sim.history().is_none());
}

#[test]
fn resume_uses_a_history_only_in_the_state_it_was_taken_in() {
    let mut a = scene(0.5);
    run(&mut a, 40);
    let history = a.history().unwrap();
    let (q, qd, object) = (a.q(), a.qd(), a.object_state(0).unwrap());
    let put = |sim: &mut Simulation| {
        sim.set_state(&q, &qd)?;
        sim.set_object_state(0, &object)
    };
    let after_a = run(&mut a, 100);

    // Its own state: bit for bit, whatever the simulation did before.
    let mut b = scene(0.5);
    run(&mut b, 7);
    assert!(b.resume(Some(&history), put).unwrap());
    assert_eq!(run(&mut b, 100), after_a, "resumed with its history");

    // No history: the state alone, the same in a fresh simulation as in one mid-contact.
    let mut fresh = scene(0.5);
    assert!(!fresh.resume(None, put).unwrap());
    let alone = run(&mut fresh, 100);
    assert_ne!(
        alone, after_a,
        "the state alone should not continue bit for bit (else this test shows nothing)"
    );
    let mut busy = scene(0.5);
    run(&mut busy, 60);
    assert!(!busy.contacts().is_empty(), "mid-contact");
    assert!(!busy.resume(None, put).unwrap());
    assert_eq!(run(&mut busy, 100), alone, "no history: the state alone");

    // A state edited after the history was taken: the history is not used.
    let nudged_qd: Vec<f64> = qd.iter().map(|v| v + 1e-3).collect();
    let nudged = |sim: &mut Simulation| {
        sim.set_state(&q, &nudged_qd)?;
        sim.set_object_state(0, &object)
    };
    let mut c = scene(0.5);
    run(&mut c, 60);
    assert!(!c.resume(Some(&history), nudged).unwrap());
    let rapier_rounded: Vec<f64> = nudged_qd.iter().map(|v| *v as f32 as f64).collect();
    assert_eq!(c.qd(), rapier_rounded, "the edited state stays");
    let mut d = scene(0.5);
    assert!(!d.resume(None, nudged).unwrap());
    assert_eq!(run(&mut c, 100), run(&mut d, 100), "an edited state alone");

    // A history of another scene is not used either.
    let mut e = scene(0.7);
    let mut f = scene(0.7);
    run(&mut e, 60);
    assert!(!e.resume(Some(&history), put).unwrap());
    assert!(!f.resume(None, put).unwrap());
    assert_eq!(
        run(&mut e, 100),
        run(&mut f, 100),
        "another scene's history"
    );
}
