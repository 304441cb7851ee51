//! `sacsim export`: a run's deterministic policy as an ONNX model.

use anyhow::{Context, Result};

use crate::cli::ExportArgs;

/// Exports the policy of `args.run_dir`'s checkpoint to `args.onnx`.
pub fn run(args: ExportArgs) -> Result<i32> {
    let (policy, spec) = crate::eval::load_policy(&args.run_dir, args.step, args.current_env)?;
    let info = policy.export_info(Some(&spec));
    policy
        .export_onnx(&args.onnx, &info)
        .with_context(|| format!("{}: cannot export the policy", args.run_dir.display()))?;
    println!(
        "wrote {} (policy of {} at step {}: obs {} -> action {}, opset {})",
        args.onnx.display(),
        spec.id,
        policy.step(),
        policy.obs_dim(),
        policy.act_dim(),
        sacsim_sac::onnx::OPSET
    );
    Ok(0)
}
