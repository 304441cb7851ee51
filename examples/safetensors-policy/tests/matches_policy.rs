//! The example evaluates trained policies to sacsim's own `Policy::act` within 1e-6: short runs
//! of Pendulum, the Reacher and the 7-joint arm, both SAC variants, several checkpoints each, on
//! observations from real rollouts and scaled copies of them.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use sacsim_envs::EnvConfig;
use sacsim_sac::{Policy, RunConfig, SacConfig, Trainer, Variant};

/// The bound on the scaled copies. Both sides run the network in float32 (`Policy` on its
/// GEMM, the example with f64 sums rounded once per activation): observations scaled by 3 drive
/// the hidden layers to larger values, whose float32 rounding `tanh` passes on where it is not
/// saturated; the action's own float32 quantum near 2 is 2.4e-7. Measured: up to 9.7e-7 on
/// these cases (AVX2), so 1e-5 as the ONNX export's bar.
const SCALED_TOLERANCE: f64 = 1e-5;

struct Quiet;
impl sacsim_sac::Callback for Quiet {}

/// Observations of `id` under random actions (one rollout's worth per episode), and the same
/// scaled by 3, where the squash saturates.
fn observations(id: &str, rows: usize) -> Vec<Vec<f64>> {
    let mut env = EnvConfig::id(id).spec().unwrap().make().unwrap();
    let (low, high) = (
        env.action_space().low.clone(),
        env.action_space().high.clone(),
    );
    let mut obs = env.reset(Some(7)).unwrap();
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut out = Vec::new();
    while out.len() < rows / 2 {
        out.push(obs.clone());
        let action: Vec<f64> = (0..low.len())
            .map(|j| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                low[j] + u * (high[j] - low[j])
            })
            .collect();
        let t = env.step(&action).unwrap();
        obs = if t.info.terminated || t.info.truncated {
            env.reset(None).unwrap()
        } else {
            t.obs
        };
    }
    let scaled: Vec<Vec<f64>> = out
        .iter()
        .map(|o| o.iter().map(|v| 3.0 * v).collect())
        .collect();
    out.extend(scaled);
    out
}

/// A short run of `id` with checkpoints at steps 200, 400 and 600.
fn train(id: &str, variant: Variant, dir: &Path) -> Vec<PathBuf> {
    let mut sac = SacConfig::preset_of(id, variant).unwrap();
    sac.learning_starts = 150;
    sac.eval_episodes = 1;
    sac.eval_interval = 0;
    sac.seed = 4;
    let mut trainer = Trainer::new(
        RunConfig {
            env: EnvConfig::id(id),
            sac,
        },
        1,
    )
    .unwrap();
    [200, 400, 600]
        .into_iter()
        .map(|step| {
            trainer.run(step, &mut Quiet).unwrap();
            trainer.save_checkpoint(dir).unwrap()
        })
        .collect()
}

/// The example's actions for `obs`, one row each.
fn example(model: &Path, low: &[f64], high: &[f64], obs: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let join = |v: &[f64]| {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut child = Command::new(env!("CARGO_BIN_EXE_safetensors-policy"))
        .arg(model)
        .args(["--low", &join(low), "--high", &join(high)])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let text: String = obs
        .iter()
        .map(|o| {
            o.iter()
                .map(|v| format!("{v:e}"))
                .collect::<Vec<_>>()
                .join(" ")
                + "\n"
        })
        .collect();
    // Written from a thread: the example answers line by line, and a full stdout pipe would
    // otherwise stop both sides.
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || stdin.write_all(text.as_bytes()).unwrap());
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| l.split(' ').map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn the_example_acts_as_sacsims_policy() {
    let root = std::env::temp_dir().join(format!("sacsim-example-{}", std::process::id()));
    let (mut worst_real, mut worst_scaled) = (0.0f64, 0.0f64);
    for id in ["pendulum", "reacher", "reach-arm7"] {
        let obs = observations(id, 1000);
        for variant in [Variant::Sac, Variant::SacV] {
            let dir = root.join(format!("{id}-{}", variant.name()));
            for ck in train(id, variant, &dir) {
                let mut policy = Policy::load_checkpoint(&ck).unwrap();
                let (low, high) = policy.action_bounds();
                let (low, high) = (low.to_vec(), high.to_vec());
                let got = example(&ck.join("model.safetensors"), &low, &high, &obs);
                assert_eq!(got.len(), obs.len());
                let ad = policy.act_dim();
                let flat: Vec<f64> = obs.iter().flatten().copied().collect();
                let mut want = vec![0.0; obs.len() * ad];
                policy.act(&flat, obs.len(), &mut want);
                for (i, row) in got.iter().enumerate() {
                    assert_eq!(row.len(), ad);
                    for j in 0..ad {
                        let d = (row[j] - want[i * ad + j]).abs();
                        // Real observations to 1e-6; the scaled copies (the second half) to
                        // 1e-5, as the ONNX export: see `SCALED_TOLERANCE`.
                        let (tolerance, worst) = if i < obs.len() / 2 {
                            (1e-6, &mut worst_real)
                        } else {
                            (SCALED_TOLERANCE, &mut worst_scaled)
                        };
                        *worst = worst.max(d);
                        assert!(
                            d <= tolerance,
                            "{id} {} {}: row {i} action {j}: example {} vs Policy {}",
                            variant.name(),
                            ck.display(),
                            row[j],
                            want[i * ad + j]
                        );
                    }
                }
            }
        }
    }
    eprintln!(
        "worst |example - Policy| over 3 envs x 2 variants x 3 checkpoints: \
         {worst_real:e} on rollouts, {worst_scaled:e} on their copies scaled by 3"
    );
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn bad_input_is_named() {
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_safetensors-policy"))
            .args(args)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    assert!(run(&[]).contains("usage"));
    assert!(
        run(&["/no/such.safetensors", "--low", "0", "--high", "1"])
            .contains("/no/such.safetensors")
    );
    let junk = std::env::temp_dir().join(format!("sacsim-junk-{}.safetensors", std::process::id()));
    std::fs::write(&junk, b"junk").unwrap();
    let e = run(&[junk.to_str().unwrap(), "--low", "0", "--high", "1"]);
    assert!(e.contains("not a safetensors file"), "{e}");
    assert!(run(&["m", "--low", "x", "--high", "1"]).contains("--low: \"x\" is not a number"));
    let _ = std::fs::remove_file(junk);
}
