//! How far rapier-urdf's import of each link's inertia is from the robot file's tensor, for every
//! URDF or MJCF file named: the largest element of the difference over the largest moment. The
//! rapier backend keeps the import where this is f32 rounding (up to 3e-6) and sets the
//! principal frame itself elsewhere (`sacsim_sim::engine::inertia_set_by_sacsim`).
//!
//! `cargo run --release -p sacsim-sim --example inertia_import -- FILE...`

fn main() {
    let mut rows = Vec::new();
    for path in std::env::args().skip(1) {
        match sacsim_sim::RobotDescription::from_file(&path) {
            Ok(d) => {
                let set = sacsim_sim::engine::inertia_set_by_sacsim(&d);
                for (link, error) in sacsim_sim::engine::inertia_import_errors(&d) {
                    let by = if set.contains(&link) {
                        "sacsim"
                    } else {
                        "rapier-urdf"
                    };
                    rows.push((error, format!("{path} {link}"), by));
                }
            }
            Err(e) => println!(
                "{path}: not loaded: {}",
                e.to_string().lines().next().unwrap_or("")
            ),
        }
    }
    rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("import error (of the largest moment), link, whose principal frame rapier steps on");
    for (error, what, by) in rows {
        println!("{error:9.2e}  {what}  {by}");
    }
}
