//! Training is bit-identical to recorded weights: 50 updates of each variant and network size on
//! a fixed minibatch, hashed (FNV-1a of every weight's bits), for 1 and 2 threads.
//!
//! The hashes are those of the current summation order. It changed on purpose twice, for
//! speed: gemm's AVX-512 kernels (they sum in another order than its AVX2 ones), and then the
//! actor's gradient as the sum of two fixed row blocks' (so both threads share the actor's
//! backward), the thin heads' forward as a lane-wise dot product, and the critics' input
//! gradient taken at the action columns only. Every other restructuring (the one-skeleton
//! update, the trained-network unit) left every case bit-identical, which this test checked
//! against hashes recorded before it. The elementwise kernels (`src/simd.rs`) give the same bits
//! at every vector width; the GEMM kernels do not, so a machine without AVX-512 needs its hashes
//! recorded, as does one whose C library computes `tanh`/`exp` differently
//! (`cargo run --release -p sacsim-sac --example update_loop -- 50 1`).

use std::sync::Arc;

use sacsim_envs::WorkerPool;
use sacsim_sac::{Agent, Batch, SacConfig, Variant};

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

const CASES: &[Case] = &[
    Case {
        name: "sac 256x256",
        variant: Variant::Sac,
        hidden: 256,
        intervals: (1, 1),
        avx512: SAC_AVX512,
        avx2: Some(SAC_AVX512),
    },
    Case {
        name: "sac-v 256x256",
        variant: Variant::SacV,
        hidden: 256,
        intervals: (1, 1),
        avx512: SAC_V_AVX512,
        avx2: Some(SAC_V_AVX512),
    },
    Case {
        name: "sac 128x128, actor and target every 2nd update",
        variant: Variant::Sac,
        hidden: 128,
        intervals: (2, 2),
        avx512: SAC_128_AVX512,
        avx2: Some(SAC_128_AVX512),
    },
    Case {
        name: "sac-v 128x128, actor and target every 2nd update",
        variant: Variant::SacV,
        hidden: 128,
        intervals: (2, 2),
        avx512: SAC_V_128_AVX512,
        avx2: Some(SAC_V_128_AVX512),
    },
];

// On an AVX2-only machine (AMD EPYC, gemm's AVX2 kernels), recorded with 1 and 2 threads, every
// case gives the AVX-512 hashes to the bit: these sizes' products sum in the same order on both.
const SAC_AVX512: u64 = 0x0406_bf68_3501_798a;
const SAC_V_AVX512: u64 = 0x2461_9672_fd92_2cc1;
const SAC_128_AVX512: u64 = 0xa927_d001_3ede_5c59;
const SAC_V_128_AVX512: u64 = 0x03cd_f41b_90f1_6471;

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
