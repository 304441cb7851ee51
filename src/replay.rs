//! `sacsim replay`: record episodes of a trained policy with Rerun, for any environment.
//!
//! Nothing here knows an environment: what is drawn comes from [`sacsim_envs::Env::scene`].
//! Entities (Z-up, metres):
//! - `world/robot/<link>`: each URDF link's pose, its visual geometry under
//!   `world/robot/<link>/visual_<k>`; `world/robot/joints`: the joint origins.
//! - `world/task/<marker>`: the markers the task declares (goal, end effector, ...), and
//!   `world/task/<marker>_trail` for those with a trail.
//! - Plots, grouped one per view: `plots/actions/<joint>`, `plots/reward/{total,<term>}`,
//!   `plots/task/{<series>,success}` (e.g. distance and success).
//!
//! A blueprint is sent with the recording: the 3D view takes the left two thirds, the three
//! plots share the right third. Timelines: `step` (global, episodes one after another) and
//! `episode`.

use anyhow::{Context, Result, bail};
use rerun::RecordingStream;
use rerun::blueprint::{
    Blueprint, BlueprintActivation, Horizontal, Spatial3DView, TimeSeriesView, Vertical,
};
use sacsim_envs::{Env, MarkerShape};
use sacsim_sim::{Geometry, Simulation, Transform};

use crate::cli::ReplayArgs;
use crate::eval::load_policy;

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
                Geometry::Mesh { path: file, .. } => match rerun::Asset3D::from_file_path(file) {
                    Ok(asset) => rec.log_static(path.as_str(), &asset)?,
                    Err(e) => eprintln!(
                        "warning: link '{}': mesh {} not drawn: {e}",
                        link.name,
                        file.display()
                    ),
                },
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

fn rgba(c: [f32; 4]) -> rerun::Color {
    color(Some(c))
}

/// The layout: the 3D scene large on the left, the three plot groups stacked on the right.
fn send_layout(rec: &RecordingStream) -> Result<()> {
    let plots = Vertical::new([
        TimeSeriesView::new("actions")
            .with_origin("plots/actions")
            .into(),
        TimeSeriesView::new("reward")
            .with_origin("plots/reward")
            .into(),
        TimeSeriesView::new("task").with_origin("plots/task").into(),
    ]);
    let root = Horizontal::new([
        Spatial3DView::new("scene").with_origin("world").into(),
        plots.into(),
    ])
    .with_column_shares([2.0, 1.0]);
    Blueprint::new(root).send(
        rec,
        BlueprintActivation {
            make_active: true,
            make_default: true,
        },
    )?;
    Ok(())
}

/// Records `episodes` episodes of `act` on `env`, drawing what its scene declares.
fn record(
    rec: &RecordingStream,
    env: &mut dyn Env,
    act: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    action_names: &[String],
    episodes: usize,
    seed: u64,
) -> Result<()> {
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let mut obs = env.reset(Some(sacsim_envs::derive_seed(seed, 0)))?;
    if let Some(sim) = env.scene().and_then(|s| s.robot) {
        log_robot_geometry(rec, sim)?;
    }
    let mut step = 0i64;
    for ep in 0..episodes {
        if ep > 0 {
            obs = env.reset(Some(sacsim_envs::derive_seed(seed, ep as u64)))?;
        }
        let mut trails: Vec<(String, Vec<[f32; 3]>)> = Vec::new();
        loop {
            rec.set_time_sequence("step", step);
            rec.set_time_sequence("episode", ep as i64);
            log_scene(rec, env, &mut trails)?;
            let action = act(&obs);
            let t = env.step(&action)?;
            for (name, a) in action_names.iter().zip(&action) {
                log_scalar(rec, &format!("plots/actions/{name}"), *a)?;
            }
            log_scalar(rec, "plots/reward/total", t.info.reward)?;
            for (name, v) in env.reward_terms().iter().zip(&t.terms) {
                log_scalar(rec, &format!("plots/reward/{name}"), *v)?;
            }
            if let Some(s) = t.info.success {
                log_scalar(rec, "plots/task/success", if s { 1.0 } else { 0.0 })?;
            }
            obs = t.obs;
            step += 1;
            if t.info.terminated || t.info.truncated {
                rec.set_time_sequence("step", step);
                log_scene(rec, env, &mut trails)?;
                break;
            }
        }
    }
    Ok(())
}

/// Logs the robot's pose, the task's markers (extending their trails) and its series.
fn log_scene(
    rec: &RecordingStream,
    env: &dyn Env,
    trails: &mut Vec<(String, Vec<[f32; 3]>)>,
) -> Result<()> {
    let Some(scene) = env.scene() else {
        return Ok(());
    };
    if let Some(sim) = scene.robot {
        log_robot_pose(rec, sim)?;
    }
    for m in &scene.markers {
        let path = format!("world/task/{}", m.name);
        match m.shape {
            MarkerShape::Points(ref points) => rec.log(
                path.as_str(),
                &rerun::Points3D::new(points.iter().map(|&p| pos(p)))
                    .with_radii([m.radius])
                    .with_colors([rgba(m.rgba)]),
            )?,
            MarkerShape::Point(p) => {
                rec.log(
                    path.as_str(),
                    &rerun::Points3D::new([pos(p)])
                        .with_radii([m.radius])
                        .with_colors([rgba(m.rgba)]),
                )?;
                if m.trail {
                    let trail = match trails.iter_mut().find(|(n, _)| n == m.name) {
                        Some((_, t)) => t,
                        None => {
                            trails.push((m.name.to_string(), Vec::new()));
                            &mut trails.last_mut().expect("just pushed").1
                        }
                    };
                    trail.push(pos(p));
                    rec.log(
                        format!("{path}_trail").as_str(),
                        &rerun::LineStrips3D::new([trail.clone()])
                            .with_radii([m.radius * 0.2])
                            .with_colors([rgba(m.rgba)]),
                    )?;
                }
            }
            MarkerShape::Segment(a, b) => rec.log(
                path.as_str(),
                &rerun::LineStrips3D::new([[pos(a), pos(b)]])
                    .with_radii([m.radius])
                    .with_colors([rgba(m.rgba)]),
            )?,
        }
    }
    for (name, v) in &scene.series {
        log_scalar(rec, &format!("plots/task/{name}"), *v)?;
    }
    Ok(())
}

pub fn run(args: ReplayArgs) -> Result<i32> {
    if args.episodes == 0 {
        bail!("--episodes 0: expected at least 1");
    }
    let (mut policy, spec) = load_policy(&args.run_dir, args.checkpoint, args.current_env)?;
    let ck = policy.checkpoint_path().to_path_buf();
    let mut env = spec.make()?;
    // The env names its action dimensions (an arm: its actuated joints in action order).
    let action_names = env.action_names();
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
    send_layout(&rec)?;
    let ad = policy.act_dim();
    let mut act = |obs: &[f64]| {
        let mut a = vec![0.0; ad];
        policy.act(obs, 1, &mut a);
        a
    };
    record(
        &rec,
        env.as_mut(),
        &mut act,
        &action_names,
        args.episodes,
        args.seed,
    )?;
    rec.flush_blocking()
        .context("cannot finish the recording")?;
    drop(rec);
    println!(
        "recorded {} {} episode(s) of {} (checkpoint {}) to {target}",
        args.episodes,
        spec.id,
        args.run_dir.display(),
        ck.display()
    );
    if !args.spawn && args.connect.is_none() {
        println!("open it with: rerun {}", out.display());
    }
    Ok(0)
}
