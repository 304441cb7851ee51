//! The Reacher's robot file moved two per-engine facts into itself (the rapier-calibrated elbow
//! limit, now `engine="rapier"`, and the substeps per engine): the earlier text, kept here as
//! it was, gives the physics of today's on both engines, bit for bit, and a run recorded on it
//! still matches its env.

use sacsim_envs::{
    EngineKind, EnvParams, EnvRecord, REACHER_CHAIN_SUBSTEPS, REACHER_DT, REACHER_RAPIER_SUBSTEPS,
    REACHER_URDF, REACHER_URDF_EARLIER, ReacherOptions, SoftLimit, fnv1a64,
};
use sacsim_sim::{RobotDescription, SimParameters, Simulation};

/// `assets/urdf/reacher.urdf` before the move (commit c99681d to 74e3f98).
const EARLIER: &str = include_str!("data/reacher_before_engine_facts.urdf");

fn description(text: &str) -> RobotDescription {
    RobotDescription::from_str_with_base(
        text,
        "reacher.urdf",
        std::path::Path::new("../../assets/urdf"),
    )
    .unwrap()
}

/// What the earlier build gave each engine: the file's elbow limit on rapier; on the chain
/// engine, the Reacher module replaced it with MuJoCo's defaults.
fn earlier_on(engine: EngineKind) -> RobotDescription {
    let mut d = description(EARLIER);
    if engine == EngineKind::Chain {
        for j in d.joints.iter_mut().filter(|j| j.name == "joint1") {
            j.soft_limit = Some(SoftLimit::default());
        }
    }
    d
}

fn params(engine: EngineKind, substeps: usize) -> SimParameters {
    SimParameters {
        dt: REACHER_DT,
        substeps,
        gravity: [0.0, 0.0, -9.81],
        engine,
        ..SimParameters::default()
    }
}

/// Steps both descriptions through the same 400 torques, pressing the elbow limit, and returns
/// the two state histories as bits.
fn histories(earlier: RobotDescription, now: RobotDescription, p: SimParameters) -> [Vec<u64>; 2] {
    [earlier, now].map(|d| {
        let mut sim = Simulation::new(d, p).unwrap();
        sim.set_state(&[0.3, 2.5], &[0.0, 1.0]).unwrap();
        let mut bits = Vec::new();
        for i in 0..400 {
            let t = i as f64 * 0.05;
            sim.step(&[t.sin(), (1.7 * t).cos()]).unwrap();
            bits.extend(sim.q().iter().chain(sim.qd().iter()).map(|x| x.to_bits()));
        }
        bits
    })
}

#[test]
fn the_earlier_text_is_the_one_recorded_as_same_physics() {
    assert_eq!(
        REACHER_URDF_EARLIER,
        &[fnv1a64(EARLIER.as_bytes()).as_str()]
    );
    assert_ne!(fnv1a64(REACHER_URDF.as_bytes()), REACHER_URDF_EARLIER[0]);
}

#[test]
fn each_engine_gets_the_limits_and_substeps_it_had() {
    let now = description(REACHER_URDF);
    for engine in EngineKind::ALL {
        let then = earlier_on(engine);
        assert_eq!(then.links, now.links);
        for (a, b) in then.joints.iter().zip(&now.joints) {
            assert_eq!(a.name, b.name);
            let resolved = match engine {
                // The chain backend's own rule for a limit the file leaves to it.
                EngineKind::Chain if b.lower.is_finite() => {
                    Some(b.soft_limit_on(engine).unwrap_or_default())
                }
                _ => b.soft_limit_on(engine),
            };
            assert_eq!(a.soft_limit, resolved, "{engine}, joint {}", a.name);
            let mut a = a.clone();
            let mut b = b.clone();
            (a.soft_limit, a.engine_soft_limits) = (None, Vec::new());
            (b.soft_limit, b.engine_soft_limits) = (None, Vec::new());
            assert_eq!(a, b);
        }
    }
    assert_eq!(
        now.substeps_on(EngineKind::Rapier),
        Some(REACHER_RAPIER_SUBSTEPS)
    );
    assert_eq!(
        now.substeps_on(EngineKind::Chain),
        Some(REACHER_CHAIN_SUBSTEPS)
    );
    assert_eq!(
        (REACHER_RAPIER_SUBSTEPS, REACHER_CHAIN_SUBSTEPS),
        (6, 2),
        "the substeps of the earlier build"
    );
    assert_eq!(ReacherOptions::default().substeps, 6);
    assert_eq!(ReacherOptions::on(EngineKind::Chain).substeps, 2);
}

#[test]
fn both_engines_step_the_earlier_and_the_current_file_bit_for_bit() {
    for (engine, substeps) in [
        (EngineKind::Rapier, REACHER_RAPIER_SUBSTEPS),
        (EngineKind::Chain, REACHER_CHAIN_SUBSTEPS),
    ] {
        let [then, now] = histories(
            earlier_on(engine),
            description(REACHER_URDF),
            params(engine, substeps),
        );
        assert_eq!(then, now, "{engine}");
    }
    // The check can fail: the rapier-calibrated limit on the chain engine steps other bits.
    let [then, now] = histories(
        description(EARLIER),
        description(REACHER_URDF),
        params(EngineKind::Chain, 2),
    );
    assert_ne!(then, now);
}

#[test]
fn a_run_recorded_on_the_earlier_text_still_matches_its_env() {
    let spec = sacsim_envs::spec("reacher", &EnvParams::new()).unwrap();
    let now = EnvRecord::of(&spec);
    let mut then = now.clone();
    then.files[0].fnv1a64 = fnv1a64(EARLIER.as_bytes());
    then.files[0].bytes = EARLIER.len();
    then.files[0].same_physics_as.clear();
    assert_eq!(then.differences(&now), Vec::<String>::new());
    assert!(now.fingerprints().contains(&then.fingerprint()));
    assert_ne!(then.fingerprint(), now.fingerprint());

    // Any other text is a change.
    then.files[0].fnv1a64 = fnv1a64(b"another reacher.urdf");
    let changes = then.differences(&now);
    assert_eq!(changes.len(), 1, "{changes:?}");
    assert!(changes[0].contains("has changed"), "{changes:?}");
    assert!(!now.fingerprints().contains(&then.fingerprint()));
}

/// A saved record is read back without the build's knowledge of earlier texts, and written
/// without it.
#[test]
fn same_physics_hashes_are_never_saved() {
    let spec = sacsim_envs::spec("reacher", &EnvParams::new()).unwrap();
    let now = EnvRecord::of(&spec);
    assert_eq!(now.files[0].same_physics_as, REACHER_URDF_EARLIER);
    let text = serde_json::to_string(&now).unwrap();
    assert!(!text.contains(REACHER_URDF_EARLIER[0]), "{text}");
}
