//! The SAC update allocates nothing of its own after warm-up: activations, gradients and
//! minibatch buffers are preallocated. A counting global allocator checks it, for both variants
//! and both thread counts. The only allocations left are the `gemm` crate's packing buffers
//! inside each product, counted apart.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use sacsim_envs::WorkerPool;
use sacsim_sac::{Agent, Batch, SacConfig, Variant};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static GEMM_ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

fn count() {
    if sacsim_sac::inside_gemm() {
        GEMM_ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    } else {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn update_allocates_nothing_after_warm_up() {
    for variant in [Variant::Sac, Variant::SacV] {
        for threads in [1, 2] {
            let mut c = SacConfig::preset_of("reacher", sacsim_sac::Variant::Sac).unwrap();
            c.variant = variant;
            c.hidden = vec![64, 64];
            c.batch_size = 128;
            let mut agent = Agent::new(&c, 10, 2, Arc::new(WorkerPool::new(threads)));
            let mut batch = Batch::new(128, 10, 2);
            for (i, v) in batch
                .obs
                .iter_mut()
                .chain(batch.next_obs.iter_mut())
                .enumerate()
            {
                *v = ((i as f32) * 0.37).sin();
            }
            let mut obs = vec![0.1f64; 10 * 4];
            let mut action = vec![0.0f32; 2 * 4];
            for _ in 0..3 {
                agent.update(&batch);
                agent.act(&obs, 4, false, &mut action);
            }
            let before = ALLOCATIONS.load(Ordering::SeqCst);
            let gemm_before = GEMM_ALLOCATIONS.load(Ordering::SeqCst);
            for i in 0..20 {
                agent.update(&batch);
                obs[0] = i as f64 * 0.01;
                agent.act(&obs, 4, false, &mut action);
            }
            let after = ALLOCATIONS.load(Ordering::SeqCst);
            assert_eq!(
                after - before,
                0,
                "{variant:?} with {threads} threads allocated"
            );
            let gemm = GEMM_ALLOCATIONS.load(Ordering::SeqCst) - gemm_before;
            eprintln!(
                "{variant:?}, {threads} threads: 0 own allocations, {} inside gemm per update",
                gemm / 20
            );
        }
    }
}
