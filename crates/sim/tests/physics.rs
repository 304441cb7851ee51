//! Physics invariants of the rapier multibody as sacsim builds it from URDF.

use std::path::PathBuf;

use sacsim_sim::{RobotDescription, SimParameters, Simulation};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn asset(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/urdf")
        .join(name)
}

/// Max |energy - initial| over 10 s of an undamped double pendulum released from 60 degrees,
/// as a fraction of its swing energy (the energy above the hanging rest state).
fn double_pendulum_drift(substeps: usize) -> f64 {
    let params = SimParameters {
        substeps,
        ..SimParameters::default()
    };
    let mut sim = Simulation::from_file(data("double_pendulum.urdf"), params).expect("loads");
    let rest = sim.mechanical_energy();
    sim.set_state(&[std::f64::consts::FRAC_PI_3, 0.0], &[0.0, 0.0])
        .unwrap();
    let e0 = sim.mechanical_energy();
    let swing = e0 - rest;
    assert!(swing > 4.0, "swing energy {swing}");
    let mut worst: f64 = 0.0;
    let mut elbow: f64 = 0.0;
    for _ in 0..1000 {
        sim.step(&[0.0, 0.0]).unwrap();
        worst = worst.max((sim.mechanical_energy() - e0).abs());
        elbow = elbow.max(sim.q()[1].abs());
    }
    // The motion really happened: the elbow swung far from its start.
    assert!(elbow > 0.5, "elbow swung only {elbow}");
    worst / swing
}

/// An undamped double pendulum conserves energy in continuous time. rapier integrates
/// semi-implicitly (first order), which dissipates a little: the drift stays bounded (no growth,
/// no blow-up) and shrinks in proportion to the substep length.
#[test]
fn undamped_double_pendulum_energy_stays_bounded() {
    let coarse = double_pendulum_drift(4);
    let fine = double_pendulum_drift(16);
    eprintln!(
        "double pendulum from 60 deg, 10 s: max |energy drift| {:.2}% (4 substeps), {:.2}% (16 substeps) of swing energy",
        coarse * 100.0,
        fine * 100.0
    );
    assert!(coarse < 0.15, "drift {coarse} at 4 substeps");
    assert!(fine < 0.05, "drift {fine} at 16 substeps");
    assert!(
        fine < 0.4 * coarse,
        "first-order convergence: {fine} vs {coarse}"
    );
}

/// A single link about a vertical hinge under constant effort accelerates at
/// effort / (inertia about the axis + armature), with effort = gear * control.
#[test]
fn constant_torque_gives_torque_over_inertia_plus_armature() {
    let text = std::fs::read_to_string(data("spinner.urdf")).unwrap();
    // Same robot without damping, so the acceleration is the torque's alone.
    let text = text.replace("<dynamics damping=\"0.05\"/>", "");
    let d = RobotDescription::from_str_with_base(&text, "spinner.urdf", &data("")).unwrap();
    let mut sim = Simulation::new(d, SimParameters::default()).unwrap();
    let control = 0.3;
    let expected = 2.0 * control / (0.03 + 0.02);
    let steps = 100;
    for _ in 0..steps {
        sim.step(&[control]).unwrap();
    }
    let measured = sim.qd()[0] / (steps as f64 * 0.01);
    let err = (measured - expected).abs() / expected;
    eprintln!(
        "constant torque: acceleration {measured:.5} vs {expected:.5} rad/s^2, error {:.4}%",
        err * 100.0
    );
    assert!(err < 0.01, "relative error {err}");
    // The torque applies for the step it is given to only: with zero control the speed holds.
    let v = sim.qd()[0];
    sim.step(&[0.0]).unwrap();
    assert!(
        (sim.qd()[0] - v).abs() < 1e-4 * v.abs(),
        "{} vs {v}",
        sim.qd()[0]
    );
}

/// Viscous joint damping c on total inertia I decays speed as exp(-c t / I).
#[test]
fn damping_decays_velocity_at_the_expected_rate() {
    let mut sim = Simulation::from_file(data("spinner.urdf"), SimParameters::default()).unwrap();
    sim.set_state(&[0.0], &[3.0]).unwrap();
    for _ in 0..100 {
        sim.step(&[0.0]).unwrap();
    }
    let expected = 3.0 * (-0.05 * 1.0 / 0.05f64).exp();
    let measured = sim.qd()[0];
    let err = (measured - expected).abs() / expected;
    eprintln!(
        "damping: qd(1 s) {measured:.5} vs {expected:.5}, error {:.4}%",
        err * 100.0
    );
    assert!(err < 0.01, "relative error {err}");
}

/// The bundled pendulum (1 kg point bob, 1 m) swings with period 2 pi sqrt(l / g) at small angles.
#[test]
fn pendulum_small_angle_period_matches_analytic() {
    let mut sim = Simulation::from_file(asset("pendulum.urdf"), SimParameters::default()).unwrap();
    let amplitude = 0.02;
    sim.set_state(&[amplitude], &[0.0]).unwrap();
    // Time the first three downward zero crossings, interpolating inside the step.
    let mut crossings = Vec::new();
    let mut prev = amplitude;
    while crossings.len() < 3 && sim.time() < 20.0 {
        let t0 = sim.time();
        sim.step(&[0.0]).unwrap();
        let q = sim.q()[0];
        if prev > 0.0 && q <= 0.0 {
            crossings.push(t0 + 0.01 * prev / (prev - q));
        }
        prev = q;
    }
    assert_eq!(crossings.len(), 3);
    let period = (crossings[2] - crossings[0]) / 2.0;
    let expected = 2.0 * std::f64::consts::PI * (1.0f64 / 9.81).sqrt();
    let err = (period - expected).abs() / expected;
    eprintln!(
        "pendulum: period {period:.5} s vs {expected:.5} s, error {:.4}%",
        err * 100.0
    );
    assert!(err < 0.01, "relative error {err}");
}

/// Two simulations built the same way and driven the same way agree to the bit.
#[test]
fn identical_runs_are_bitwise_equal() {
    let run = || {
        let mut sim =
            Simulation::from_file(asset("reacher.urdf"), SimParameters::default()).unwrap();
        sim.set_state(&[0.3, -1.0], &[2.0, -1.0]).unwrap();
        let mut trace = Vec::new();
        for i in 0..300 {
            let u = ((i as f64) * 0.1).sin();
            sim.step(&[u, -u * 0.5]).unwrap();
            trace.extend(sim.q().iter().chain(sim.qd().iter()).map(|x| x.to_bits()));
        }
        trace
    };
    assert_eq!(run(), run());
}

/// The elbow of the Reacher arm stops at its URDF limit of 3 rad under full torque.
#[test]
fn joint_limit_holds() {
    let mut sim = Simulation::from_file(asset("reacher.urdf"), SimParameters::default()).unwrap();
    let mut max_q: f64 = 0.0;
    for _ in 0..200 {
        sim.step(&[0.0, 1.0]).unwrap();
        max_q = max_q.max(sim.q()[1]);
    }
    assert!(max_q > 2.9 && max_q < 3.02, "elbow reached {max_q}");
}

/// Forward kinematics of the Reacher fingertip: 0.1 m link then 0.11 m to the tip, at z = 0.01.
#[test]
fn reacher_fingertip_forward_kinematics() {
    let mut sim = Simulation::from_file(asset("reacher.urdf"), SimParameters::default()).unwrap();
    let (q0, q1) = (0.7, -1.2);
    sim.set_state(&[q0, q1], &[0.0, 0.0]).unwrap();
    let tip = sim.link_pose_by_name("fingertip").unwrap().translation;
    let x = 0.1 * q0.cos() + 0.11 * (q0 + q1).cos();
    let y = 0.1 * q0.sin() + 0.11 * (q0 + q1).sin();
    for (a, b) in tip.iter().zip([x, y, 0.01]) {
        assert!((a - b).abs() < 1e-6, "{tip:?} vs {x} {y}");
    }
    assert!(sim.link_pose_by_name("nope").is_err());
}

/// A robot with every supported joint type, as public arm descriptions have them: revolute,
/// continuous, prismatic and fixed joints, meshes relative to the file, a mimic joint.
#[test]
fn mixed_joint_types_load_and_move_under_gravity() {
    let path = data("mixed_arm.urdf");
    let d = RobotDescription::from_file(&path).unwrap();
    assert_eq!(d.dof(), 4);
    assert_eq!(d.root, "world");
    let kinds: Vec<&str> = d.movable_joints().map(|j| j.kind.as_str()).collect();
    assert_eq!(kinds, ["continuous", "revolute", "prismatic", "prismatic"]);
    let shoulder = d.joints.iter().find(|j| j.name == "shoulder").unwrap();
    assert_eq!(
        (shoulder.gear, shoulder.armature, shoulder.lower),
        (50.0, 0.01, -1.5)
    );
    let spin = d.joints.iter().find(|j| j.name == "spin").unwrap();
    assert_eq!((spin.damping, spin.lower), (0.2, f64::NEG_INFINITY));
    // Meshes resolve against the file's folder; their collision copies are skipped with a warning.
    let base = &d.links[d.link_index("base").unwrap()];
    match &base.visuals[0].geometry {
        sacsim_sim::Geometry::Mesh { path: p, scale } => {
            assert_eq!(p, &data("meshes/base.stl"));
            assert_eq!(scale, &[0.001; 3]);
        }
        other => panic!("expected a mesh, got {other:?}"),
    }
    assert!(
        d.warnings.iter().any(|w| w.contains("mesh")),
        "{:?}",
        d.warnings
    );
    assert!(
        d.warnings.iter().any(|w| w.contains("mimic")),
        "{:?}",
        d.warnings
    );
    assert!((d.total_mass() - 5.05).abs() < 1e-12);
    // Released at q = 0 the horizontal upper arm falls (shoulder about +y: positive q lowers
    // the arm's tip); the slider stays within its limits.
    let mut sim = Simulation::new(d, SimParameters::default()).unwrap();
    for _ in 0..50 {
        sim.step(&[0.0; 4]).unwrap();
    }
    let q = sim.q();
    assert!(q[1] > 0.1, "shoulder {q:?}");
    assert!(q[2] >= -0.0501 && q[2] <= 0.1001, "slider {q:?}");
    assert!(q.iter().all(|v| v.is_finite()));
    // The tool frame (a fixed child of the slider) has a pose.
    let tool = sim.link_pose_by_name("tool").unwrap();
    assert!(tool.translation[2] < 0.24, "{tool:?}");
}
