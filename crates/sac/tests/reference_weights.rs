//! Training is bit-identical to recorded weights: 50 updates of each variant and network size on
//! a fixed minibatch, hashed (FNV-1a of every weight's bits), for 1 and 2 threads.
//!
//! Two recorded hashes, by the GEMM kernel the `gemm` crate picks at run time: with AVX-512 its
//! kernels sum in another order than with AVX2 (a deliberate change of summation order, for
//! speed). The elementwise kernels (`src/simd.rs`) give the same bits at every vector width, so
//! the AVX2 hash is also that of the code before the rewrite. The policy's `tanh`/`exp` come
//! from the C library: a machine with another libm may need its hash recorded
//! (`cargo run --release -p sacsim-sac --example update_loop -- 50 1`).

use std::sync::Arc;

use sacsim_envs::WorkerPool;
use sacsim_sac::{Agent, Batch, SacConfig, Variant};

/// Recorded with AVX-512 GEMM kernels.
const AVX512: u64 = 0xda82_501b_5d65_e70c;
/// Recorded with AVX2 GEMM kernels; also the hash of the code before the speed work.
const AVX2: u64 = 0xf086_975c_ef30_eff3;

/// One recorded case: a variant and network size, with its hashes by GEMM kernel family.
struct Case {
    name: &'static str,
    variant: Variant,
    hidden: usize,
    /// `actor_update_interval` and `target_update_interval`.
    intervals: (u64, u64),
    avx512: u64,
    avx2: Option<u64>,
}

/// Recorded before the crate's update was restructured into one skeleton for both variants
/// (the refactor must leave every case bit-identical).
const CASES: &[Case] = &[
    Case {
        name: "sac 256x256",
        variant: Variant::Sac,
        hidden: 256,
        intervals: (1, 1),
        avx512: AVX512,
        avx2: Some(AVX2),
    },
    Case {
        name: "sac-v 256x256",
        variant: Variant::SacV,
        hidden: 256,
        intervals: (1, 1),
        avx512: SAC_V_AVX512,
        avx2: None,
    },
    Case {
        name: "sac 128x128, actor and target every 2nd update",
        variant: Variant::Sac,
        hidden: 128,
        intervals: (2, 2),
        avx512: SAC_128_AVX512,
        avx2: None,
    },
    Case {
        name: "sac-v 128x128, actor and target every 2nd update",
        variant: Variant::SacV,
        hidden: 128,
        intervals: (2, 2),
        avx512: SAC_V_128_AVX512,
        avx2: None,
    },
];

const SAC_V_AVX512: u64 = 0x29e4_9554_9349_4c83;
const SAC_128_AVX512: u64 = 0x1c1a_5658_27d3_5757;
const SAC_V_128_AVX512: u64 = 0x2923_aa0a_4ec1_8caf;

fn weights_hash(case: &Case, threads: usize) -> u64 {
    let mut config = SacConfig::preset_of("reacher", case.variant).unwrap();
    config.hidden = vec![case.hidden, case.hidden];
    config.batch_size = 256;
    config.actor_update_interval = case.intervals.0;
    config.target_update_interval = case.intervals.1;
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
    let avx512 = std::arch::is_x86_feature_detected!("avx512f");
    #[cfg(target_arch = "x86_64")]
    let avx2 =
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    let (avx512, avx2) = (false, false);
    let mut failures = Vec::new();
    let mut checked = 0;
    for case in CASES {
        let (want, kernels) = if avx512 {
            (case.avx512, "AVX-512")
        } else if avx2 && let Some(h) = case.avx2 {
            (h, "AVX2")
        } else if avx2 {
            continue;
        } else {
            panic!(
                "no weights recorded for this CPU's GEMM kernels (neither AVX-512 nor AVX2): record them with the update_loop example"
            );
        };
        for threads in [1, 2] {
            let got = weights_hash(case, threads);
            checked += 1;
            if got != want {
                failures.push(format!(
                    "{}, {threads} threads, {kernels} GEMM kernels: weights fnv1a {got:016x}, recorded {want:016x}",
                    case.name
                ));
            }
        }
    }
    assert!(
        checked > 0,
        "no case has weights recorded for this CPU's GEMM kernels"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
