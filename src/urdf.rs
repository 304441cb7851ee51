//! `sacsim robot` (alias `sacsim urdf`): inspect and simulate a URDF or MJCF robot.

use anyhow::{Context, Result, bail};
use sacsim_sim::{RobotDescription, SimParameters, Simulation};
use serde_json::json;

use crate::cli::UrdfArgs;

fn limit(v: f64) -> serde_json::Value {
    if v.is_finite() {
        json!(v)
    } else {
        serde_json::Value::Null
    }
}

pub fn run(args: UrdfArgs) -> Result<i32> {
    let d = RobotDescription::from_file(&args.file)?;
    for w in &d.warnings {
        eprintln!("warning: {}: {w}", args.file.display());
    }
    let mut trajectory = Vec::new();
    if let Some(seconds) = args.simulate {
        if !(seconds.is_finite() && seconds >= 0.0) {
            bail!("--simulate {seconds}: expected a non-negative number of seconds");
        }
        if !(args.dt.is_finite() && args.dt > 0.0 && args.dt <= 0.1) {
            bail!("--dt {}: expected a timestep in (0, 0.1] seconds", args.dt);
        }
        let params = SimParameters {
            dt: args.dt,
            substeps: args.substeps,
            ..SimParameters::default()
        };
        let mut sim = Simulation::new(d.clone(), params)
            .with_context(|| format!("{}: cannot build the simulation", args.file.display()))?;
        let zeros = vec![0.0; sim.dof()];
        if let Some(q0) = &args.q0 {
            if q0.len() != sim.dof() {
                bail!(
                    "--q0: {} values given, expected {} (one per degree of freedom: {})",
                    q0.len(),
                    sim.dof(),
                    d.movable_joints()
                        .map(|j| j.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
            sim.set_state(q0, &zeros)
                .map_err(|e| anyhow::anyhow!("--q0: {e}"))?;
        }
        let steps = (seconds / args.dt).round() as u64;
        let every = (0.1 / args.dt).round().max(1.0) as u64;
        trajectory.push((0.0, sim.q()));
        for i in 1..=steps {
            sim.step(&zeros)?;
            if i % every == 0 {
                trajectory.push((i as f64 * args.dt, sim.q()));
            }
        }
        if let Some((_, q)) = trajectory.last()
            && q.iter().any(|v| !v.is_finite())
        {
            {
                bail!(
                    "{}: the simulation became non-finite (check masses and inertias)",
                    args.file.display()
                );
            }
        }
    }
    if args.q0.is_some() && args.simulate.is_none() {
        bail!("--q0 is where --simulate starts: pass --simulate SECONDS too");
    }
    if args.json {
        let out = json!({
            "name": d.name,
            "format": d.format.as_str(),
            "warnings": d.warnings,
            "links": d.links.iter().map(|l| json!({"name": l.name, "mass": l.mass})).collect::<Vec<_>>(),
            "joints": d.joints.iter().map(|j| json!({
                "name": j.name,
                "type": j.kind.as_str(),
                "axis": j.axis,
                "lower": limit(j.lower),
                "upper": limit(j.upper),
                "damping": j.damping,
                "armature": j.armature,
                "reference": j.reference,
                "gear": j.gear,
                "parent": j.parent,
                "child": j.child,
            })).collect::<Vec<_>>(),
            "dof": d.dof(),
            "mass": d.total_mass(),
            "trajectory": trajectory.iter().map(|(t, q)| json!({"t": t, "q": q})).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(0);
    }
    println!(
        "robot {} ({}, {})",
        d.name,
        args.file.display(),
        d.format.as_str().to_uppercase()
    );
    println!("links ({}):", d.links.len());
    for l in &d.links {
        println!("  {:<32} mass {:.6} kg", l.name, l.mass);
    }
    println!("joints ({}):", d.joints.len());
    for j in &d.joints {
        let lim = if j.lower.is_finite() || j.upper.is_finite() {
            format!("[{}, {}]", j.lower, j.upper)
        } else {
            "unlimited".to_string()
        };
        let reference = if j.reference != 0.0 {
            format!("  starts at {}", j.reference)
        } else {
            String::new()
        };
        println!(
            "  {:<28} {:<10} axis [{:.3} {:.3} {:.3}]  limits {lim}  damping {}  armature {}  gear {}{reference}",
            j.name,
            j.kind.as_str(),
            j.axis[0],
            j.axis[1],
            j.axis[2],
            j.damping,
            j.armature,
            j.gear
        );
    }
    println!("dof {}", d.dof());
    println!("total mass {:.6} kg", d.total_mass());
    if !trajectory.is_empty() {
        let names: Vec<&str> = d.movable_joints().map(|j| j.name.as_str()).collect();
        println!("t (s)    {}", names.join("  "));
        for (t, q) in &trajectory {
            let qs: Vec<String> = q.iter().map(|v| format!("{v:+.5}")).collect();
            println!("{t:<8.3} {}", qs.join("  "));
        }
    }
    Ok(0)
}
