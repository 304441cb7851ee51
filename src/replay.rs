//! `sacsim replay`: record episodes of a trained policy with Rerun.
//!
//! Entities (Z-up, metres):
//! - `world/arena`: the Reacher's 0.6 m border; `world/robot/<link>`: each URDF link's pose, with
//!   its visual geometry under `world/robot/<link>/visual_<k>`; `world/robot/joints`: joint
//!   positions; `world/fingertip`, `world/target`, `world/fingertip_trail`.
//! - Pendulum: `world/pendulum/rod`, `world/pendulum/bob`.
//! - Time series: `actions/<i>`, `reward/total`, `reward/<term>`, `distance` (Reacher),
//!   `theta` (Pendulum).
//!
//! Timelines: `step` (global, episodes one after another) and `episode`.

use anyhow::{Context, Result, bail};
use rerun::RecordingStream;
use sacsim_envs::{
    Env, EnvKind, PENDULUM_MAX_EPISODE_STEPS, Pendulum, REACHER_MAX_EPISODE_STEPS, Reacher,
    ReacherOptions, TimeLimit,
};
use sacsim_sac::{Agent, Trainer};
use sacsim_sim::{Geometry, Simulation, Transform};

use crate::cli::ReplayArgs;
use crate::eval::pick_checkpoint;

fn quat(t: &Transform) -> rerun::Quaternion {
    rerun::Quaternion::from_xyzw(t.rotation.map(|v| v as f32))
}

fn pos(p: [f64; 3]) -> [f32; 3] {
    p.map(|v| v as f32)
}

fn color(rgba: Option<[f32; 4]>) -> rerun::Color {
    let c = rgba.unwrap_or([0.6, 0.6, 0.65, 1.0]);
    rerun::Color::from_unmultiplied_rgba(
        (c[0] * 255.0) as u8,
        (c[1] * 255.0) as u8,
        (c[2] * 255.0) as u8,
        (c[3] * 255.0) as u8,
    )
}

/// Logs every link's visual geometry, static, in its link frame.
fn log_robot_geometry(rec: &RecordingStream, sim: &Simulation) -> Result<()> {
    for link in &sim.description().links {
        for (k, v) in link.visuals.iter().enumerate() {
            let path = format!("world/robot/{}/visual_{k}", link.name);
            rec.log_static(
                path.as_str(),
                &rerun::Transform3D::from_translation(pos(v.origin.translation))
                    .with_quaternion(quat(&v.origin)),
            )?;
            let c = color(v.rgba);
            match &v.geometry {
                Geometry::Box { size } => rec.log_static(
                    path.as_str(),
                    &rerun::Boxes3D::from_sizes([pos(*size)]).with_colors([c]),
                )?,
                Geometry::Cylinder { radius, length } => rec.log_static(
                    path.as_str(),
                    &rerun::Cylinders3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                        .with_colors([c]),
                )?,
                Geometry::Capsule { radius, length } => rec.log_static(
                    path.as_str(),
                    // Rerun's capsule runs from z = 0 to z = length; URDF's is centred.
                    &rerun::Capsules3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                        .with_translations([[0.0, 0.0, -(*length as f32) / 2.0]])
                        .with_colors([c]),
                )?,
                Geometry::Sphere { radius } => rec.log_static(
                    path.as_str(),
                    &rerun::Ellipsoids3D::from_radii([*radius as f32]).with_colors([c]),
                )?,
                Geometry::Mesh { path: file, .. } => {
                    if file.is_file() {
                        let asset = rerun::Asset3D::from_file_path(file)
                            .with_context(|| format!("cannot read mesh {}", file.display()))?;
                        rec.log_static(path.as_str(), &asset)?;
                    }
                }
            }
        }
    }
    Ok(())
}

/// Logs every link's pose and the joint positions at the current time.
fn log_robot_pose(rec: &RecordingStream, sim: &Simulation) -> Result<()> {
    let d = sim.description();
    for (i, link) in d.links.iter().enumerate() {
        let p = sim.link_pose(i);
        rec.log(
            format!("world/robot/{}", link.name).as_str(),
            &rerun::Transform3D::from_translation(pos(p.translation)).with_quaternion(quat(&p)),
        )?;
    }
    let joints: Vec<[f32; 3]> = d
        .joints
        .iter()
        .filter_map(|j| {
            let parent = d.link_index(&j.parent)?;
            Some(pos(sim.point_in_world(parent, j.origin.translation)))
        })
        .collect();
    rec.log(
        "world/robot/joints",
        &rerun::Points3D::new(joints)
            .with_radii([0.006])
            .with_colors([rerun::Color::from_rgb(230, 230, 230)]),
    )?;
    Ok(())
}

fn log_scalar(rec: &RecordingStream, path: &str, v: f64) -> Result<()> {
    rec.log(path, &rerun::Scalars::single(v))?;
    Ok(())
}

fn act(agent: &mut Agent, obs: &[f64], low: &[f64], high: &[f64]) -> Vec<f64> {
    let mut a = vec![0.0f32; low.len()];
    agent.act(obs, 1, true, &mut a);
    let mut out = vec![0.0; low.len()];
    sacsim_sac::scale_actions(&a, low, high, &mut out);
    out
}

fn replay_reacher(
    rec: &RecordingStream,
    agent: &mut Agent,
    substeps: usize,
    episodes: usize,
    seed: u64,
) -> Result<()> {
    let mut env = TimeLimit::new(
        Reacher::new(ReacherOptions::with_substeps(substeps))?,
        REACHER_MAX_EPISODE_STEPS,
    );
    let space = env.action_space().clone();
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let h = 0.3f32;
    rec.log_static(
        "world/arena",
        &rerun::LineStrips3D::new([[
            [-h, -h, 0.0],
            [h, -h, 0.0],
            [h, h, 0.0],
            [-h, h, 0.0],
            [-h, -h, 0.0],
        ]])
        .with_radii([0.004])
        .with_colors([rerun::Color::from_rgb(120, 120, 120)]),
    )?;
    log_robot_geometry(rec, env.inner().simulation())?;
    let mut step = 0i64;
    for ep in 0..episodes {
        let mut obs = env.reset(Some(sacsim_envs::derive_seed(seed, ep as u64)));
        let mut trail: Vec<[f32; 3]> = Vec::new();
        let target = env.inner().target();
        loop {
            rec.set_time_sequence("step", step);
            rec.set_time_sequence("episode", ep as i64);
            let r = env.inner();
            log_robot_pose(rec, r.simulation())?;
            let tip = pos(r.fingertip());
            trail.push(tip);
            rec.log(
                "world/fingertip",
                &rerun::Points3D::new([tip])
                    .with_radii([0.011])
                    .with_colors([rerun::Color::from_rgb(0, 200, 150)]),
            )?;
            rec.log(
                "world/target",
                &rerun::Points3D::new([[target[0] as f32, target[1] as f32, 0.01]])
                    .with_radii([0.009])
                    .with_colors([rerun::Color::from_rgb(230, 50, 50)]),
            )?;
            rec.log(
                "world/fingertip_trail",
                &rerun::LineStrips3D::new([trail.clone()])
                    .with_radii([0.002])
                    .with_colors([rerun::Color::from_rgb(0, 160, 120)]),
            )?;
            let action = act(agent, &obs, &space.low, &space.high);
            let t = env.step(&action)?;
            for (j, a) in action.iter().enumerate() {
                log_scalar(rec, &format!("actions/{j}"), *a)?;
            }
            log_scalar(rec, "reward/total", t.info.reward)?;
            for (name, v) in env.reward_terms().iter().zip(&t.terms) {
                log_scalar(rec, &format!("reward/{name}"), *v)?;
            }
            log_scalar(
                rec,
                "distance",
                (t.obs[8].powi(2) + t.obs[9].powi(2)).sqrt(),
            )?;
            obs = t.obs;
            step += 1;
            if t.info.terminated || t.info.truncated {
                break;
            }
        }
    }
    Ok(())
}

fn replay_pendulum(
    rec: &RecordingStream,
    agent: &mut Agent,
    episodes: usize,
    seed: u64,
) -> Result<()> {
    let mut env = TimeLimit::new(Pendulum::new(), PENDULUM_MAX_EPISODE_STEPS);
    let space = env.action_space().clone();
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    rec.log_static(
        "world/pendulum/pivot",
        &rerun::Points3D::new([[0.0f32, 0.0, 0.0]]).with_radii([0.04]),
    )?;
    let mut step = 0i64;
    for ep in 0..episodes {
        let mut obs = env.reset(Some(sacsim_envs::derive_seed(seed, ep as u64)));
        loop {
            rec.set_time_sequence("step", step);
            rec.set_time_sequence("episode", ep as i64);
            let [theta, _] = env.inner().state();
            // theta = 0 is upright; the rod swings in the x-z plane.
            let bob = [theta.sin() as f32, 0.0, theta.cos() as f32];
            rec.log(
                "world/pendulum/rod",
                &rerun::LineStrips3D::new([[[0.0, 0.0, 0.0], bob]])
                    .with_radii([0.03])
                    .with_colors([rerun::Color::from_rgb(200, 80, 60)]),
            )?;
            rec.log(
                "world/pendulum/bob",
                &rerun::Points3D::new([bob])
                    .with_radii([0.08])
                    .with_colors([rerun::Color::from_rgb(60, 60, 200)]),
            )?;
            log_scalar(rec, "theta", sacsim_envs::angle_normalize(theta))?;
            let action = act(agent, &obs, &space.low, &space.high);
            let t = env.step(&action)?;
            log_scalar(rec, "actions/0", action[0])?;
            log_scalar(rec, "reward/total", t.info.reward)?;
            obs = t.obs;
            step += 1;
            if t.info.terminated || t.info.truncated {
                break;
            }
        }
    }
    Ok(())
}

pub fn run(args: ReplayArgs) -> Result<i32> {
    if args.episodes == 0 {
        bail!("--episodes 0: expected at least 1");
    }
    let ck = pick_checkpoint(&args.run_dir, args.checkpoint)?;
    let mut trainer = Trainer::load_for_eval(&ck, 1)
        .with_context(|| format!("{}: cannot load the checkpoint", args.run_dir.display()))?;
    let config = trainer.config().clone();
    let builder = rerun::RecordingStreamBuilder::new("sacsim");
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run_dir.join("replay.rrd"));
    let (rec, target) = if args.spawn {
        (
            builder
                .spawn()
                .context("--spawn: cannot start the Rerun viewer (is `rerun` on PATH?)")?,
            "a spawned viewer".to_string(),
        )
    } else if let Some(addr) = &args.connect {
        (
            builder
                .connect_grpc_opts(addr.clone())
                .with_context(|| format!("--connect {addr}"))?,
            addr.clone(),
        )
    } else {
        if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty())
            && !parent.is_dir()
        {
            {
                bail!(
                    "--out {}: folder {} does not exist",
                    out.display(),
                    parent.display()
                );
            }
        }
        (
            builder
                .save(&out)
                .with_context(|| format!("--out {}: cannot create the recording", out.display()))?,
            out.display().to_string(),
        )
    };
    match config.env {
        EnvKind::Reacher => replay_reacher(
            &rec,
            trainer.agent_mut(),
            config.reacher_substeps,
            args.episodes,
            args.seed,
        )?,
        EnvKind::Pendulum => replay_pendulum(&rec, trainer.agent_mut(), args.episodes, args.seed)?,
    }
    rec.flush_blocking()
        .context("cannot finish the recording")?;
    drop(rec);
    println!(
        "recorded {} {} episode(s) of {} (checkpoint {}) to {target}",
        args.episodes,
        config.env,
        args.run_dir.display(),
        ck.display()
    );
    if !args.spawn && args.connect.is_none() {
        println!("open it with: rerun {}", out.display());
    }
    Ok(0)
}
