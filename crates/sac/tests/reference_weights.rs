//! Training is bit-identical to the weights recorded before the update was rewritten for speed:
//! 50 updates of the 256x256 twin-Q agent on a fixed minibatch, hashed (FNV-1a of every weight's
//! bits), for 1 and 2 threads.
//!
//! Two recorded hashes, by the GEMM kernel the `gemm` crate picks at run time: with AVX-512 its
//! kernels sum in another order than with AVX2 (a deliberate change of summation order, for
//! speed). The elementwise kernels (`src/simd.rs`) give the same bits at every vector width, so
//! the AVX2 hash is also that of the code before the rewrite. The policy's `tanh`/`exp` come
//! from the C library: a machine with another libm may need its hash recorded
//! (`cargo run --release -p sacsim-sac --example update_loop -- 50 1`).

use std::sync::Arc;

use sacsim_envs::WorkerPool;
use sacsim_sac::{Agent, Batch, SacConfig};

/// Recorded with AVX-512 GEMM kernels.
const AVX512: u64 = 0xda82_501b_5d65_e70c;
/// Recorded with AVX2 GEMM kernels; also the hash of the code before the speed work.
const AVX2: u64 = 0xf086_975c_ef30_eff3;

fn weights_hash(threads: usize) -> u64 {
    let mut config = SacConfig::preset_of("reacher", sacsim_sac::Variant::Sac).unwrap();
    config.hidden = vec![256, 256];
    config.batch_size = 256;
    let mut agent = Agent::new(&config, 10, 2, Arc::new(WorkerPool::new(threads)));
    let batch = Batch::uniform_random(256, 10, 2, 1);
    for _ in 0..50 {
        agent.update(&batch);
    }
    agent.parameter_digest()
}

#[test]
fn fifty_updates_give_the_recorded_weights() {
    #[cfg(target_arch = "x86_64")]
    let (want, kernels) = if std::arch::is_x86_feature_detected!("avx512f") {
        (AVX512, "AVX-512")
    } else if std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
    {
        (AVX2, "AVX2")
    } else {
        panic!(
            "no weights recorded for this CPU's GEMM kernels (neither AVX-512 nor AVX2): record them with the update_loop example"
        );
    };
    #[cfg(not(target_arch = "x86_64"))]
    let (want, kernels): (u64, &str) = panic!(
        "no weights recorded for this architecture: record them with the update_loop example"
    );
    for threads in [1, 2] {
        let got = weights_hash(threads);
        assert_eq!(
            got, want,
            "{threads} threads, {kernels} GEMM kernels: weights fnv1a {got:016x}, recorded {want:016x}"
        );
    }
}
