//! One physics step of the Pusher's arm from rest, on rapier and on the chain engine's Euler
//! (which is MuJoCo's to 1e-11): a unit torque on each joint in turn, and how far rapier's joint
//! velocities after the step are from the chain engine's, relative to the chain's. From rest
//! there is no Coriolis term and no limit is near, so what differs is the mass matrix each
//! engine builds from `assets/urdf/pusher.urdf`. Up to 2.6e-5 while rapier-urdf's import turned
//! the wrist flex link's principal inertia frame by a quarter turn; f32 rounding since the rapier
//! backend sets that frame itself (README, "Pusher"; `docs/bench/pusher_one_step.txt`).
//!
//! `cargo run --release -p sacsim-envs --example pusher_one_step`

use sacsim_sim::{EngineKind, Integrator, RobotDescription, SimParameters, Simulation};

/// A pose of the arm away from every joint limit (the object's and the goal's slides at 0).
const POSE: [f64; 7] = [0.3, 0.4, 0.2, -1.0, 0.3, -0.5, 0.2];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut description = RobotDescription::from_str_with_base(
        sacsim_envs::PUSHER_URDF,
        "assets/urdf/pusher.urdf",
        std::path::Path::new("assets/urdf"),
    )?;
    // Contact-free, as the chain engine is.
    description.self_collision = false;
    let sim = |engine, integrator| {
        Simulation::new(
            description.clone(),
            SimParameters {
                dt: 0.01,
                substeps: 1,
                gravity: [0.0; 3],
                engine,
                integrator,
            },
        )
    };
    let mut rapier = sim(EngineKind::Rapier, Integrator::Rk4)?;
    let mut chain = sim(EngineKind::Chain, Integrator::Euler)?;
    let n = rapier.dof();
    let mut q = vec![0.0; n];
    q[..7].copy_from_slice(&POSE);
    let rest = vec![0.0; n];
    println!(
        "unit torque on joint j for 0.01 s from rest: (rapier - chain) / |chain| of each arm joint's velocity"
    );
    let mut worst: f64 = 0.0;
    for j in 0..7 {
        let mut u = vec![0.0; n];
        u[j] = 1.0;
        for s in [&mut rapier, &mut chain] {
            s.set_state(&q, &rest)?;
            s.step(&u)?;
        }
        let (r, c) = (rapier.qd(), chain.qd());
        let norm = c[..7].iter().map(|x| x * x).sum::<f64>().sqrt();
        let rel: Vec<f64> = (0..7).map(|i| (r[i] - c[i]) / norm).collect();
        worst = rel.iter().fold(worst, |m, x| m.max(x.abs()));
        let row: Vec<String> = rel.iter().map(|x| format!("{x:+.1e}")).collect();
        println!("  j{j}: {}", row.join(" "));
    }
    println!("largest: {worst:.1e}");
    Ok(())
}
