//! Physics invariants of the rapier multibody as sacsim builds it from URDF, and the chain engine
//! against it.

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

/// The elbow of the Reacher arm stops at its soft URDF limit of 3 rad under full torque: it
/// swings in at about 35 rad/s, passes the limit by a bounded amount, and settles where the
/// soft limit's model puts it, `(1 - d) torque / (d k I)` past the limit.
#[test]
fn joint_limit_holds() {
    let mut sim = Simulation::from_file(asset("reacher.urdf"), SimParameters::default()).unwrap();
    let soft = sim.description().joints[1]
        .soft_limit_on(sacsim_sim::EngineKind::Rapier)
        .expect("the elbow's limit is soft on rapier");
    let mut max_q: f64 = 0.0;
    for _ in 0..400 {
        sim.step(&[0.0, 1.0]).unwrap();
        max_q = max_q.max(sim.q()[1]);
    }
    assert!(max_q > 3.05 && max_q < 3.3, "elbow reached {max_q}");
    // Past `width` the impedance is dmax; the elbow's effective inertia is its armature and
    // the distal links' inertia about the elbow.
    let (d, k, _) = soft.coefficients(1.0);
    let inertia =
        1.0 + 3.917566e-5 + 0.0356047167 * 0.05 * 0.05 + 1.675516e-7 + 0.0041887902 * 0.11 * 0.11;
    let want = (1.0 - d) * 200.0 / (d * k * inertia);
    let got = sim.q()[1] - 3.0;
    assert!(
        (got - want).abs() < 0.03 * want,
        "settled {got} past the limit, model {want}"
    );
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
    // Meshes resolve against the file's folder; a collision mesh of one triangle spans no volume
    // and is skipped with a warning.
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

/// A one-joint arm: a hinge about z (gravity along -z does no work) with armature 1 and a small
/// link, limited to [-1, 1] rad, with the given extension element inside the joint.
fn one_joint(extension: &str) -> Simulation {
    let urdf = format!(
        r#"<robot name="one" xmlns:sacsim="urn:sacsim">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0.05 0 0"/><mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="100" velocity="100"/>
    <sacsim:armature value="1.0"/>
    {extension}
  </joint>
</robot>"#
    );
    let description =
        RobotDescription::from_str_with_base(&urdf, "one.urdf", std::path::Path::new("."))
            .expect("loads");
    let params = SimParameters {
        dt: 0.01,
        substeps: 8,
        gravity: [0.0, 0.0, -9.81],
        ..SimParameters::default()
    };
    Simulation::new(description, params).expect("builds")
}

/// The joint's effective inertia: armature plus the link's inertia about the hinge.
const INERTIA: f64 = 1.0 + 1e-5 + 0.01 * 0.05 * 0.05;

/// Constant impedance d = 0.5 and time constant 0.05 s: the reference dynamics are a critically
/// damped spring with `d k = 2 d / (dmax^2 tc^2) = 400` and `d b = 2 d / (dmax tc) = 40`.
const SOFT: &str = r#"<sacsim:soft_limit solref="0.05 1" solimp="0.5 0.5 0.001 0.5 2"/>"#;

/// A steady torque pressing a soft limit settles where MuJoCo's model puts it: the limit
/// absorbs the fraction d of the torque and its spring balances the rest,
/// `r = (1 - d) torque / (d k I)`.
#[test]
fn steady_push_on_a_soft_limit_settles_at_the_predicted_violation() {
    for (torque, side) in [(10.0, 1.0), (-6.0, -1.0)] {
        let mut sim = one_joint(SOFT);
        sim.set_state(&[side], &[0.0]).unwrap();
        for _ in 0..300 {
            sim.step(&[torque]).unwrap();
        }
        let want = (1.0 - 0.5) * torque.abs() / (400.0 * INERTIA);
        let got = (sim.q()[0] - side) * side;
        eprintln!("torque {torque}: violation {got:.6} rad, model {want:.6} rad");
        assert!(
            (got - want).abs() <= 0.01 * want,
            "torque {torque}: violation {got} vs model {want}"
        );
        assert!(sim.qd()[0].abs() < 1e-4, "settled: {}", sim.qd()[0]);
    }
}

/// Released from rest at a violation `r0`, the soft limit pushes the joint back as the
/// critically damped reference dynamics, `r0 (1 + w t) exp(-w t)` with `w = 1 / timeconst`,
/// until its force `d I (b u + k x)` reaches zero (a limit only pushes): with `b = 80` and
/// `k = 800` that is at `t = 0.05 s`. From there the joint coasts out at the velocity it had,
/// `-r0 w^2 t exp(-w t)`, leaving the limit at `t = 0.15 s`.
#[test]
fn released_soft_limit_decays_with_its_time_constant() {
    let mut sim = one_joint(SOFT);
    let r0 = 0.05;
    sim.set_state(&[1.0 + r0], &[0.0]).unwrap();
    let w: f64 = 20.0;
    let t_off = 0.05;
    let x_off = r0 * (1.0 + w * t_off) * (-w * t_off).exp();
    let u_off = -r0 * w * w * t_off * (-w * t_off).exp();
    let model = |t: f64| {
        if t <= t_off {
            r0 * (1.0 + w * t) * (-w * t).exp()
        } else {
            x_off + u_off * (t - t_off)
        }
    };
    let mut worst: f64 = 0.0;
    for k in 1..=14 {
        sim.step(&[0.0]).unwrap();
        let t = 0.01 * k as f64;
        worst = worst.max((sim.q()[0] - 1.0 - model(t)).abs());
    }
    eprintln!("soft limit release: worst deviation from the model {worst:.2e} rad of {r0}");
    assert!(worst <= 0.03 * r0, "worst deviation {worst}");
    // Past the limit only until about 0.15 s, then coasting on at the release velocity.
    for _ in 0..3 {
        sim.step(&[0.0]).unwrap();
    }
    assert!(sim.q()[0] < 1.0, "back inside by 0.17 s: {}", sim.q()[0]);
    let v = sim.qd()[0];
    assert!(
        (v - u_off).abs() < 0.05 * u_off.abs(),
        "coasting at {v}, model {u_off}"
    );
}

/// Without the extension the limit stays hard: a steady push and a 20 rad/s impact pass it by
/// no more than rapier's tolerance.
#[test]
fn a_hard_limit_is_not_softened() {
    let mut sim = one_joint("");
    sim.set_state(&[1.0], &[0.0]).unwrap();
    for _ in 0..100 {
        sim.step(&[10.0]).unwrap();
    }
    assert!(sim.q()[0] - 1.0 < 1e-3, "pushed to {}", sim.q()[0]);
    sim.set_state(&[0.5], &[20.0]).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        sim.step(&[0.0]).unwrap();
        worst = worst.max(sim.q()[0] - 1.0);
    }
    assert!(worst < 1e-3, "impact passed the limit by {worst}");
    // The soft limit under the same push does give way.
    let mut soft = one_joint(SOFT);
    soft.set_state(&[1.0], &[0.0]).unwrap();
    for _ in 0..100 {
        soft.step(&[10.0]).unwrap();
    }
    assert!(soft.q()[0] - 1.0 > 5e-3);
}

/// A soft limit that is never reached leaves the dynamics exactly as without it, for step and
/// substep counts whose ratio is not exact in floating point (1/60 s in 7 substeps): a step that
/// crosses no limit is one rapier step with the configured substeps.
#[test]
fn an_untouched_soft_limit_changes_nothing() {
    for (dt, substeps) in [(1.0 / 60.0, 7), (0.02, 27), (0.02, 6)] {
        let run = |extension: &str| {
            let mut description = one_joint(extension).description().clone();
            description.joints[0].lower = -10.0;
            description.joints[0].upper = 10.0;
            let params = SimParameters {
                dt,
                substeps,
                gravity: [0.0, 0.0, -9.81],
                ..SimParameters::default()
            };
            let mut sim = Simulation::new(description, params).unwrap();
            sim.set_state(&[0.0], &[0.5]).unwrap();
            for k in 0..50 {
                sim.step(&[(k as f64 * 0.3).sin()]).unwrap();
            }
            (sim.q()[0].to_bits(), sim.qd()[0].to_bits())
        };
        assert_eq!(run(""), run(SOFT), "dt {dt}, {substeps} substeps");
    }
}

/// Runs `seconds` of the robot in `path` from `(q, qd)` with constant `controls` on both
/// engines (rapier at 1 ms with 8 substeps, the chain engine at 10 ms with 4 RK4 steps) and
/// returns the largest difference of any joint position, after checking that every joint stayed
/// inside its limits on rapier (so the engines' different limit models never came into play).
fn engines_difference(
    path: PathBuf,
    gravity: [f64; 3],
    q: &[f64],
    qd: &[f64],
    controls: &[f64],
    seconds: f64,
) -> f64 {
    let d = RobotDescription::from_file(&path).unwrap();
    let limits: Vec<[f64; 2]> = d.movable_joints().map(|j| [j.lower, j.upper]).collect();
    let run = |engine: sacsim_sim::Engine, dt: f64, substeps: usize| {
        let params = SimParameters {
            dt,
            substeps,
            gravity,
            engine,
            ..SimParameters::default()
        };
        let mut sim = Simulation::new(d.clone(), params).unwrap();
        sim.set_state(q, qd).unwrap();
        let mut trace = Vec::new();
        let every = (0.01 / dt).round() as usize;
        for k in 0..(seconds / dt).round() as usize {
            sim.step(controls).unwrap();
            if (k + 1) % every == 0 {
                trace.push(sim.q());
            }
        }
        trace
    };
    let rapier = run(sacsim_sim::Engine::Rapier, 0.001, 8);
    let chain = run(sacsim_sim::Engine::Chain, 0.01, 4);
    assert_eq!(rapier.len(), chain.len());
    let mut worst: f64 = 0.0;
    for (a, b) in rapier.iter().zip(&chain) {
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                *x > limits[i][0] && *x < limits[i][1],
                "joint {i} reached its limit: {x}"
            );
            worst = worst.max((x - y).abs());
        }
    }
    worst
}

/// The chain engine's equations of motion against rapier's on a 3-d tree of every joint type
/// (fixed, continuous about z, revolute about y, prismatic along x and z) with armature,
/// damping and gear, spinning fast without gravity: the same trajectory to 2e-4 (rad or m) over
/// 0.08 s, until the gripper, flung outward, reaches its limit.
#[test]
fn chain_engine_agrees_with_rapier_on_every_joint_type() {
    let worst = engines_difference(
        data("mixed_arm.urdf"),
        [0.0; 3],
        &[0.3, 0.0, 0.02, 0.01],
        &[3.0, 0.0, 0.1, 0.0],
        &[0.1, 0.02, 0.1, 0.0],
        0.08,
    );
    eprintln!("mixed arm: worst joint difference {worst:e}");
    assert!(worst < 2e-4, "{worst}");
}

/// The same on the 7-joint arm falling under gravity from a bent pose (joint axes along every
/// direction, origins with rotations), to 1e-3 rad over 0.4 s. The difference is rapier's own
/// first-order error: 3.0e-4 at 1 ms and 8 substeps, 7.3e-5 at 0.5 ms and 16 (measured).
#[test]
fn chain_engine_agrees_with_rapier_on_the_seven_joint_arm_under_gravity() {
    let worst = engines_difference(
        asset("arm7.urdf"),
        [0.0, 0.0, -9.81],
        &[0.3, 0.5, -0.4, -1.0, 0.6, 0.8, -0.2],
        &[0.5, -0.3, 0.8, 0.2, -1.0, 0.4, 1.5],
        &[0.0; 7],
        0.4,
    );
    eprintln!("arm7: worst joint difference {worst:e}");
    assert!(worst < 1e-3, "{worst}");
}

/// On the chain engine a joint that moves no mass and has no armature cannot be accelerated:
/// the build is refused, naming the file and the joint (rapier takes it, as before).
#[test]
fn chain_engine_refuses_a_joint_that_moves_no_mass() {
    let urdf = r#"<?xml version="1.0"?>
<robot name="bare">
  <link name="base"/>
  <link name="arm">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="flag"/>
  <joint name="shoulder" type="continuous">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="wave" type="continuous">
    <parent link="arm"/><child link="flag"/><origin xyz="0.2 0 0"/><axis xyz="0 0 1"/>
  </joint>
</robot>"#;
    let d =
        RobotDescription::from_str_with_base(urdf, "bare.urdf", std::path::Path::new(".")).unwrap();
    let params = SimParameters {
        engine: sacsim_sim::Engine::Chain,
        ..SimParameters::default()
    };
    let e = Simulation::new(d.clone(), params).unwrap_err().to_string();
    assert!(
        e.contains("bare.urdf") && e.contains("wave") && e.contains("armature"),
        "{e}"
    );
    assert!(!e.contains("shoulder"), "{e}");
    assert!(Simulation::new(d, SimParameters::default()).is_ok());
}

/// Both engines place every link the same way at the same state: translations and rotations
/// (quaternions up to sign) of every link of the 7-joint arm and of the tree of every joint type,
/// to rapier's f32 precision.
#[test]
fn both_engines_give_the_same_link_poses() {
    for (path, q) in [
        (
            asset("arm7.urdf"),
            vec![0.3, -0.5, 1.1, -1.2, 0.6, 0.8, -2.0],
        ),
        (data("mixed_arm.urdf"), vec![2.5, -0.9, 0.07, 0.015]),
    ] {
        let d = RobotDescription::from_file(&path).unwrap();
        let pose = |engine| {
            let params = SimParameters {
                engine,
                ..SimParameters::default()
            };
            let mut sim = Simulation::new(d.clone(), params).unwrap();
            sim.set_state(&q, &vec![0.0; q.len()]).unwrap();
            (0..d.links.len())
                .map(|i| sim.link_pose(i))
                .collect::<Vec<_>>()
        };
        let (r, c) = (
            pose(sacsim_sim::Engine::Rapier),
            pose(sacsim_sim::Engine::Chain),
        );
        for (i, (a, b)) in r.iter().zip(&c).enumerate() {
            for k in 0..3 {
                assert!(
                    (a.translation[k] - b.translation[k]).abs() < 1e-5,
                    "{}: link {i}: {a:?} vs {b:?}",
                    path.display()
                );
            }
            let dot: f64 = (0..4).map(|k| a.rotation[k] * b.rotation[k]).sum();
            assert!(
                dot.abs() > 1.0 - 1e-6,
                "{}: link {i}: {a:?} vs {b:?}",
                path.display()
            );
        }
    }
}

/// A rapier state that became non-finite (a huge but finite control overflows f32) is reset
/// by writing coordinates, not by displacing the NaN ones: the reset state is exactly the
/// requested one and the next steps are finite again, the same as on a fresh world.
#[test]
fn a_reset_writes_coordinates_even_after_the_state_went_non_finite() {
    let path = asset("arm7.urdf");
    let mut sim = Simulation::from_file(&path, SimParameters::default()).unwrap();
    let dof = sim.dof();
    // Finite in f64, past f32's range once integrated: the coordinates overflow to inf/NaN.
    let huge = vec![3e38; dof];
    sim.set_state(&vec![0.0; dof], &huge).unwrap();
    for _ in 0..100 {
        sim.step(&huge).unwrap();
        if sim.q().iter().chain(&sim.qd()).any(|v| !v.is_finite()) {
            break;
        }
    }
    assert!(
        sim.q().iter().chain(&sim.qd()).any(|v| !v.is_finite()),
        "the test needs a state that went non-finite: {:?}",
        sim.q()
    );
    let q0: Vec<f64> = (0..dof).map(|i| 0.1 * i as f64 - 0.2).collect();
    let zeros = vec![0.0; dof];
    sim.set_state(&q0, &zeros).unwrap();
    let mut fresh = Simulation::from_file(&path, SimParameters::default()).unwrap();
    fresh.set_state(&q0, &zeros).unwrap();
    for (a, b) in sim.q().iter().zip(&q0) {
        assert!((a - b).abs() < 1e-6, "reset to {q0:?}, reads {:?}", sim.q());
    }
    for _ in 0..20 {
        sim.step(&zeros).unwrap();
        fresh.step(&zeros).unwrap();
    }
    let (q, qf) = (sim.q(), fresh.q());
    assert!(q.iter().chain(&sim.qd()).all(|v| v.is_finite()), "{q:?}");
    // The same bits as a fresh world: the reset leaves nothing of the broken state behind.
    assert_eq!(q, qf, "after the reset {q:?}, fresh {qf:?}");
    assert_eq!(sim.qd(), fresh.qd());
}

/// A link whose `<inertial>` frame is rotated: both engines read the tensor in that frame (the
/// URDF convention), so it steps exactly as the same link with the tensor turned into the link
/// frame by hand. rapier-urdf alone drops the rotation; the rapier backend puts it back.
#[test]
fn a_rotated_inertial_frame_is_honoured_on_both_engines() {
    let link = |inertial: &str| {
        format!(
            r#"<robot name="r"><link name="base"/>
<link name="arm"><inertial>{inertial}</inertial></link>
<joint name="hinge" type="continuous"><parent link="base"/><child link="arm"/><axis xyz="1 0 0"/></joint>
</robot>"#
        )
    };
    // A quarter turn about y takes the principal x axis to -z and z to x: diag(1, 10, 20) g m^2
    // there is diag(20, 10, 1) in the link frame.
    let rotated = link(
        r#"<origin xyz="0 0.1 0" rpy="0 1.5707963267948966 0"/><mass value="2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/>"#,
    );
    let by_hand = link(
        r#"<origin xyz="0 0.1 0" rpy="0 0 0"/><mass value="2"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/>"#,
    );
    for engine in [
        sacsim_sim::EngineKind::Rapier,
        sacsim_sim::EngineKind::Chain,
    ] {
        let run = |text: &str| {
            let d = RobotDescription::from_str_with_base(text, "r.urdf", std::path::Path::new("."))
                .unwrap();
            let mut sim = Simulation::new(
                d,
                SimParameters {
                    dt: 0.01,
                    substeps: 4,
                    gravity: [0.0, 0.0, -9.81],
                    engine,
                    ..SimParameters::default()
                },
            )
            .unwrap();
            for _ in 0..20 {
                sim.step(&[0.05]).unwrap();
            }
            (sim.q()[0], sim.qd()[0])
        };
        let (a, b) = (run(&rotated), run(&by_hand));
        assert!(
            (a.0 - b.0).abs() < 1e-6 * b.0.abs().max(1e-3) && (a.1 - b.1).abs() < 1e-5 * b.1.abs(),
            "{engine:?}: rotated frame {a:?}, by hand {b:?}"
        );
    }
}

/// The chain engine's Euler is MuJoCo's `mj_Euler`: on the spinner (inertia 0.03 + armature
/// 0.02, gear 2) with strong damping D, each step of h is `a = (2 u - D qd) / (I + h D)`, then
/// `qd += h a`, `q += h qd`, the damping implicit (explicit damping, `a = (2 u - D qd) / I`,
/// would take another path: checked, so the test can tell them apart).
#[test]
fn chain_euler_steps_as_mujocos_semi_implicit_euler_with_implicit_damping() {
    let damping = 2.0;
    let text = std::fs::read_to_string(data("spinner.urdf"))
        .unwrap()
        .replace(
            "<dynamics damping=\"0.05\"/>",
            &format!("<dynamics damping=\"{damping}\"/>"),
        );
    let d = RobotDescription::from_str_with_base(&text, "spinner.urdf", &data("")).unwrap();
    let (dt, substeps) = (0.01, 2);
    let params = SimParameters {
        dt,
        substeps,
        gravity: [0.0, 0.0, -9.81],
        engine: sacsim_sim::EngineKind::Chain,
        integrator: sacsim_sim::Integrator::Euler,
    };
    let mut sim = Simulation::new(d, params).unwrap();
    sim.set_state(&[0.2], &[3.0]).unwrap();
    let (inertia, h) = (0.03 + 0.02, dt / substeps as f64);
    let (mut q, mut qd) = (0.2f64, 3.0f64);
    let (mut q_explicit, mut qd_explicit) = (q, qd);
    for k in 0..50 {
        let u = 0.3 * (k as f64 * 0.2).sin();
        sim.step(&[u]).unwrap();
        for _ in 0..substeps {
            qd += h * (2.0 * u - damping * qd) / (inertia + h * damping);
            q += h * qd;
            qd_explicit += h * (2.0 * u - damping * qd_explicit) / inertia;
            q_explicit += h * qd_explicit;
        }
        let (got_q, got_qd) = (sim.q()[0], sim.qd()[0]);
        assert!(
            (got_q - q).abs() <= 1e-12 * q.abs().max(1.0)
                && (got_qd - qd).abs() <= 1e-12 * qd.abs().max(1.0),
            "step {k}: chain Euler ({got_q}, {got_qd}), mj_Euler's update ({q}, {qd})"
        );
    }
    assert!(
        (qd - qd_explicit).abs() > 1e-3 && (q - q_explicit).abs() > 1e-3,
        "implicit and explicit damping should differ here: ({q}, {qd}) vs ({q_explicit}, {qd_explicit})"
    );
}

/// The worst joint gap, over 300 steps of 0.01 s under a torque sequence that drives joints
/// past their limits, between rapier on `integrator` and the chain engine on MuJoCo's Euler, for
/// a bundled robot (gravity on), in rad or m.
fn rapier_against_chain_euler(file: &str, integrator: sacsim_sim::Integrator) -> f64 {
    use sacsim_sim::{EngineKind, Integrator};
    let sim = |engine, integrator| {
        let params = SimParameters {
            dt: 0.01,
            substeps: 1,
            engine,
            integrator,
            ..SimParameters::default()
        };
        // The chain engine touches nothing: the Pusher's links do not collide with each other here.
        let mut description = RobotDescription::from_file(asset(file)).expect("loads");
        description.self_collision = false;
        Simulation::new(description, params).expect("builds")
    };
    let mut rapier = sim(EngineKind::Rapier, integrator);
    let mut chain = sim(EngineKind::Chain, Integrator::Euler);
    let n = chain.dof();
    let efforts: Vec<f64> = chain
        .description()
        .movable_joints()
        .map(|j| j.effort.unwrap_or(1.0).clamp(0.5, 5.0))
        .collect();
    let mut worst: f64 = 0.0;
    for k in 0..300 {
        // A square wave per joint, each with its own period: full effort one way, then the other.
        let u: Vec<f64> = (0..n)
            .map(|j| {
                let phase = (k / (20 + 7 * j)) % 2;
                if phase == 0 { efforts[j] } else { -efforts[j] }
            })
            .collect();
        rapier.step(&u).unwrap();
        chain.step(&u).unwrap();
        let (a, b) = (rapier.q(), chain.q());
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max((x - y).abs());
        }
    }
    worst
}

/// On MuJoCo's Euler (`integrator = Euler`), the rapier multibody takes the chain engine's
/// Euler step: MuJoCo's soft limits solved together, rapier's implicit Coriolis term undone, and
/// where rapier's energy guard dropped that term, its extra taken back. On every bundled robot
/// the chain engine takes, over 3 s of torques that throw the joints into their limits, the two
/// stay within 2e-4 rad; rapier's own integrator is 0.1 rad and more away.
#[test]
fn rapier_on_mujocos_euler_steps_as_the_chain_engines_euler() {
    use sacsim_sim::Integrator;
    for file in ["arm7.urdf", "planar3.urdf", "pusher.urdf", "reacher.urdf"] {
        let euler = rapier_against_chain_euler(file, Integrator::Euler);
        let own = rapier_against_chain_euler(file, Integrator::Rk4);
        eprintln!("{file}: rapier on Euler {euler:.2e}, rapier's own {own:.2e}");
        assert!(
            euler < 2e-4,
            "{file}: rapier on Euler is {euler} from the chain engine"
        );
        assert!(
            own > 50.0 * euler,
            "{file}: rapier's own integrator is only {own} away"
        );
    }
}

/// MuJoCo's Euler on rapier computes each step from the joints' torques on the chain engine's
/// model: a position servo is refused, naming the integrator and the servo, and so is a robot
/// the chain engine refuses (a joint that moves no mass), naming the joint.
#[test]
fn rapier_on_mujocos_euler_refuses_what_it_cannot_step() {
    let params = SimParameters {
        integrator: sacsim_sim::Integrator::Euler,
        ..SimParameters::default()
    };
    let mut sim = Simulation::from_file(asset("arm7.urdf"), params).expect("loads");
    let servo = sacsim_sim::PositionServo {
        stiffness: 100.0,
        damping: 10.0,
        max_force: f64::INFINITY,
    };
    let e = sim
        .set_position_servo(0, Some(servo))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("MuJoCo's Euler on rapier") && e.contains("position servo"),
        "{e}"
    );
    let idle = RobotDescription::from_file(data("idle.urdf")).expect("loads");
    let e = match Simulation::new(idle, params) {
        Ok(_) => panic!("not refused"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains("MuJoCo's Euler on rapier") && e.contains("joint name=\"spin\""),
        "{e}"
    );
}

/// Every URDF under `assets/urdf/`, sorted.
fn bundled_urdfs() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(asset(""))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
        .collect();
    files.sort();
    assert!(files.len() >= 6, "{files:?}");
    files
}

/// The largest difference, relative to the chain engine's, of the joint velocities rapier gives
/// after one step of 0.01 s from rest with a unit torque on each joint in turn, without gravity,
/// at mid-range (0.3 where a joint has no range). From rest there is no Coriolis term and no limit
/// is near, so what the two engines can differ in is the mass matrix: the chain engine builds it
/// from the description's inertias in f64.
fn mass_matrix_difference(mut d: RobotDescription) -> f64 {
    d.self_collision = false;
    let pose: Vec<f64> = d
        .movable_joints()
        .map(|j| {
            if j.lower.is_finite() && j.upper.is_finite() && j.lower < j.upper {
                0.5 * (j.lower + j.upper)
            } else {
                0.3
            }
        })
        .collect();
    let sim = |engine, integrator| {
        Simulation::new(
            d.clone(),
            SimParameters {
                dt: 0.01,
                substeps: 1,
                gravity: [0.0; 3],
                engine,
                integrator,
            },
        )
        .unwrap()
    };
    let mut rapier = sim(sacsim_sim::EngineKind::Rapier, Default::default());
    let mut chain = sim(sacsim_sim::EngineKind::Chain, sacsim_sim::Integrator::Euler);
    let n = rapier.dof();
    assert_eq!(n, pose.len());
    let rest = vec![0.0; n];
    let mut worst: f64 = 0.0;
    for j in 0..n {
        let mut u = vec![0.0; n];
        u[j] = 1.0;
        for s in [&mut rapier, &mut chain] {
            s.set_state(&pose, &rest).unwrap();
            s.step(&u).unwrap();
        }
        let (r, c) = (rapier.qd(), chain.qd());
        let norm = c.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(norm > 0.0, "joint {j} did not move");
        for (x, y) in r.iter().zip(&c) {
            worst = worst.max((x - y).abs() / norm);
        }
    }
    worst
}

/// rapier's mass matrix is the one every bundled robot file describes ([`mass_matrix_difference`]
/// to f32 precision, on every URDF under `assets/urdf/`). The Pusher's wrist flex link, whose
/// principal frame rapier-urdf's own diagonalization turned by a quarter turn, was 2.6e-5 off; a
/// wrong inertia on any link of any arm shows here.
#[test]
fn rapier_steps_the_mass_matrix_every_bundled_robot_describes() {
    for path in bundled_urdfs() {
        let worst = mass_matrix_difference(RobotDescription::from_file(&path).unwrap());
        eprintln!(
            "{}: worst relative velocity difference {worst:.1e}",
            path.display()
        );
        assert!(worst < 5e-6, "{}: {worst:.1e}", path.display());
    }
}

/// The same for links whose tensors are full (products of inertia) or tiny with close moments,
/// in frames rotated or not: rapier's principal frame is sacsim's f64 decomposition of each.
#[test]
fn rapier_steps_full_and_tiny_inertia_tensors_as_described() {
    let links = [
        // Full, in a rotated frame.
        r#"<origin xyz="0.05 0.1 0" rpy="0.3 -0.7 1.1"/><mass value="2"/><inertia ixx="0.004" ixy="0.001" ixz="-0.0005" iyy="0.01" iyz="0.002" izz="0.02"/>"#,
        // Full, in the link frame.
        r#"<origin xyz="0 0.1 0.02" rpy="0 0 0"/><mass value="1"/><inertia ixx="0.003" ixy="-0.001" ixz="0" iyy="0.003" iyz="0.0004" izz="0.001"/>"#,
        // The Pusher's wrist flex link: diagonal, tiny, the smallest moment on y.
        r#"<origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.08"/><inertia ixx="1.338e-6" ixy="0" ixz="0" iyy="2.39e-7" iyz="0" izz="1.338e-6"/>"#,
        // The same turned 0.01 rad about x, written full: rapier-urdf's frame is wrong for it
        // too, and sacsim's decomposition runs in f64.
        r#"<origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.08"/><inertia ixx="1.338e-6" ixy="0" ixz="0" iyy="2.3910989633671547e-07" iyz="-1.0989267347986527e-08" izz="1.3378901036632843e-06"/>"#,
        // Tiny and diagonal in a rotated frame.
        r#"<origin xyz="0.01 0 0" rpy="0 0.4 0.9"/><mass value="0.05"/><inertia ixx="4e-7" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1.1e-6"/>"#,
    ];
    for inertial in links {
        // Three hinges on different axes, each carrying the link, so every moment is felt; a
        // small armature keeps the chain from being dominated by it.
        let text = format!(
            r#"<robot name="r"><link name="base"/>
<link name="a"><inertial>{inertial}</inertial></link>
<link name="b"><inertial>{inertial}</inertial></link>
<link name="c"><inertial>{inertial}</inertial></link>
<joint name="j0" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint>
<joint name="j1" type="continuous"><parent link="a"/><child link="b"/><origin xyz="0 0.1 0"/><axis xyz="1 0 0"/></joint>
<joint name="j2" type="continuous"><parent link="b"/><child link="c"/><origin xyz="0 0.1 0"/><axis xyz="0 1 0"/></joint>
</robot>"#
        );
        let d = RobotDescription::from_str_with_base(&text, "r.urdf", std::path::Path::new("."))
            .unwrap();
        let worst = mass_matrix_difference(d);
        eprintln!("{inertial}: worst relative velocity difference {worst:.1e}");
        assert!(worst < 5e-6, "{inertial}: {worst:.1e}");
    }
}

/// Of the robots bundled with sacsim, only the Pusher has links whose principal inertia frame
/// rapier-urdf's diagonalization gets wrong beyond f32 rounding: the wrist flex link (a quarter
/// turn), the object (which its two slides never turn) and the shoulder pan link (3.3e-5 of its
/// largest moment, two close moments). So only its physics on rapier moved when the backend
/// began to set such frames itself: every other robot steps bit for bit as before, and its runs'
/// env records are unchanged.
#[test]
fn only_three_of_the_pushers_links_need_their_inertia_frame_set_by_sacsim() {
    for path in bundled_urdfs() {
        let d = RobotDescription::from_file(&path).unwrap();
        let set = sacsim_sim::engine::inertia_set_by_sacsim(&d);
        let expected: &[&str] = if path.ends_with("pusher.urdf") {
            &["r_shoulder_pan_link", "r_wrist_flex_link", "object"]
        } else {
            &[]
        };
        assert_eq!(set, expected, "{}", path.display());
    }
}
