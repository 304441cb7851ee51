//! The arm-object contacts sacsim's Pusher lists after each env step of one recorded case (the
//! contacts at the start of the step's last physics step), beside `docs/bench/pusher_contact_probe.py`,
//! which lists MuJoCo's: `cargo run --release -p sacsim-envs --example pusher_contact_probe -- CASE`.
//! `dist` is negative inside; the point is on the arm's shape (MuJoCo's is midway).
use sacsim_envs::{Pusher, PusherFile, PusherOptions};
use sacsim_sim::BodyRef;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let case: usize = match std::env::args().nth(1).map(|a| a.parse()) {
        Some(Ok(n)) if n < 24 => n,
        _ => return Err("usage: pusher_contact_probe CASE (0-23)".into()),
    };
    let file: PusherFile = serde_json::from_str(sacsim_envs::golden::PUSHER_V5_MUJOCO_CASES)?;
    let c = &file.cases[case];
    let mut env = Pusher::new(PusherOptions::default())?;
    env.set_state(&c.initial_qpos, &c.initial_qvel)?;
    for (k, a) in c.actions.iter().enumerate() {
        env.step_unchecked(a)?;
        let rows: Vec<String> = env
            .simulation()
            .contacts()
            .iter()
            .filter(|x| matches!(x.bodies, [BodyRef::Link(_), BodyRef::Link(_)]))
            .map(|x| {
                let [n, p] = [x.normal, x.point];
                format!(
                    "{:?} d={:.4}mm n=({:.4},{:.4},{:.4}) p=({:.4},{:.4},{:.4})",
                    x.bodies,
                    -x.depth * 1e3,
                    n[0],
                    n[1],
                    n[2],
                    p[0],
                    p[1],
                    p[2]
                )
            })
            .collect();
        if !rows.is_empty() {
            println!("{k} {}", rows.join(" | "));
        }
    }
    Ok(())
}
