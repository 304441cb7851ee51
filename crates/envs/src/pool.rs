//! A fixed pool of worker threads running indexed tasks, with panics carried to the caller.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

type Job = &'static (dyn Fn(usize) + Sync);
type Panic = Box<dyn Any + Send + 'static>;

/// Locks `m`, ignoring poison: the pool's own locks guard plain counters and a reference that
/// stay consistent whatever a task did.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

struct Shared {
    job: Mutex<Option<Job>>,
    generation: AtomicUsize,
    tasks: AtomicUsize,
    next: AtomicUsize,
    done: AtomicUsize,
    /// Workers inside `work`; counted under the `job` lock.
    active: AtomicUsize,
    shutdown: AtomicBool,
    sleepers: Mutex<usize>,
    wake: Condvar,
    /// The first panic of the current job's tasks, re-raised on the caller.
    panic: Mutex<Option<Panic>>,
}

/// The most threads a pool runs (the command line's `--threads` and Python's `threads` are
/// refused above it): more than any machine sacsim runs on has cores, and each is an OS thread.
pub const MAX_THREADS: usize = 256;

/// A fixed set of worker threads that run `f(0..tasks)` and return when all are done.
///
/// Workers spin briefly between jobs (a vectorised step of cheap envs takes microseconds, far
/// less than a thread wake-up), then sleep. Which thread runs which task varies; callers make
/// each task's result depend on its index only, so results are the same for every thread count.
///
/// A task that panics, on a worker or on the caller, is counted as finished; [`WorkerPool::run`]
/// waits until every worker has left the job and then re-raises the first panic on the caller.
/// The pool stays usable afterwards.
pub struct WorkerPool {
    threads: usize,
    /// Serialises callers: one job at a time.
    busy: Mutex<()>,
    shared: Arc<Shared>,
    handles: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for WorkerPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WorkerPool")
            .field("threads", &self.threads)
            .finish()
    }
}

const SPIN_ROUNDS: usize = 1 << 16;

fn work(shared: &Shared, job: Job) {
    let tasks = shared.tasks.load(Ordering::Acquire);
    loop {
        let i = shared.next.fetch_add(1, Ordering::AcqRel);
        if i >= tasks {
            break;
        }
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| job(i))) {
            lock(&shared.panic).get_or_insert(p);
        }
        shared.done.fetch_add(1, Ordering::AcqRel);
    }
}

impl WorkerPool {
    /// A pool of `threads` threads in all, the caller's included (so `threads - 1` are spawned),
    /// at most [`MAX_THREADS`] (a larger count is capped; the trainer and the command line
    /// refuse it by name first).
    pub fn new(threads: usize) -> Self {
        let threads = threads.min(MAX_THREADS);
        let threads = threads.max(1);
        let shared = Arc::new(Shared {
            job: Mutex::new(None),
            generation: AtomicUsize::new(0),
            tasks: AtomicUsize::new(0),
            next: AtomicUsize::new(0),
            done: AtomicUsize::new(0),
            active: AtomicUsize::new(0),
            shutdown: AtomicBool::new(false),
            sleepers: Mutex::new(0),
            wake: Condvar::new(),
            panic: Mutex::new(None),
        });
        let handles = (1..threads)
            .map(|_| {
                let shared = Arc::clone(&shared);
                std::thread::spawn(move || {
                    let mut seen = 0;
                    loop {
                        let mut spins = 0;
                        while shared.generation.load(Ordering::Acquire) == seen {
                            if shared.shutdown.load(Ordering::Acquire) {
                                return;
                            }
                            if spins < SPIN_ROUNDS {
                                spins += 1;
                                std::hint::spin_loop();
                            } else {
                                let mut sleepers = lock(&shared.sleepers);
                                *sleepers += 1;
                                while shared.generation.load(Ordering::Acquire) == seen
                                    && !shared.shutdown.load(Ordering::Acquire)
                                {
                                    sleepers = shared
                                        .wake
                                        .wait(sleepers)
                                        .unwrap_or_else(PoisonError::into_inner);
                                }
                                *sleepers -= 1;
                            }
                        }
                        seen = shared.generation.load(Ordering::Acquire);
                        let job = {
                            let guard = lock(&shared.job);
                            if guard.is_some() {
                                shared.active.fetch_add(1, Ordering::AcqRel);
                            }
                            *guard
                        };
                        if let Some(job) = job {
                            work(&shared, job);
                            shared.active.fetch_sub(1, Ordering::AcqRel);
                        }
                    }
                })
            })
            .collect();
        WorkerPool {
            threads,
            busy: Mutex::new(()),
            shared,
            handles,
        }
    }

    /// Number of threads, the caller's included.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `f(i)` for every `i` in `0..tasks` across the pool and waits for all of them. If a
    /// task panicked, the first panic is re-raised here once every task has finished and no
    /// worker holds `f` any more.
    pub fn run(&self, tasks: usize, f: &(dyn Fn(usize) + Sync)) {
        if self.threads == 1 || tasks <= 1 {
            (0..tasks).for_each(f);
            return;
        }
        let one_job_at_a_time = lock(&self.busy);
        // SAFETY: workers take the reference only while it is published under the `job` lock and
        // are counted in `active` while they use it; it is withdrawn and `active` drained to zero
        // before this function returns, so no worker uses it after `f`'s borrow ends.
        let job: Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(f) };
        // No worker is inside `work` here (the previous run drained `active`).
        self.shared.tasks.store(tasks, Ordering::Release);
        self.shared.next.store(0, Ordering::Release);
        self.shared.done.store(0, Ordering::Release);
        *lock(&self.shared.job) = Some(job);
        self.shared.generation.fetch_add(1, Ordering::AcqRel);
        if *lock(&self.shared.sleepers) > 0 {
            self.shared.wake.notify_all();
        }
        work(&self.shared, job);
        let mut spins = 0u32;
        while self.shared.done.load(Ordering::Acquire) < tasks {
            // Spin briefly, then give the core away: on a busy machine the worker we wait for
            // may need it.
            if spins < 1 << 12 {
                spins += 1;
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        *lock(&self.shared.job) = None;
        while self.shared.active.load(Ordering::Acquire) > 0 {
            std::thread::yield_now();
        }
        let panic = lock(&self.shared.panic).take();
        drop(one_job_at_a_time);
        if let Some(p) = panic {
            resume_unwind(p);
        }
    }
}

impl WorkerPool {
    /// Runs `f(i, &mut parts[i])` for every part across the pool and waits for all of them:
    /// each task gets its own part to change, and shares whatever else `f` captures read-only.
    /// Panics are carried as by [`WorkerPool::run`].
    pub fn run_each<T: Send>(&self, parts: &mut [T], f: &(dyn Fn(usize, &mut T) + Sync)) {
        /// The parts' base pointer, shared by the tasks; each task takes only its own index.
        struct Parts<T> {
            base: *mut T,
            len: usize,
        }
        // SAFETY: tasks reach the parts only through `Parts::get`, each with a distinct index
        // (`run` hands out every index in `0..len` exactly once), and `T: Send` lets each part
        // move to the thread that runs its task.
        unsafe impl<T: Send> Sync for Parts<T> {}
        impl<T> Parts<T> {
            /// # Safety
            /// Each `k` must be taken once while the parts are borrowed.
            #[allow(clippy::mut_from_ref)]
            unsafe fn get(&self, k: usize) -> &mut T {
                assert!(k < self.len, "task index out of range");
                // SAFETY: in bounds (checked above), and unique by the caller's contract.
                unsafe { &mut *self.base.add(k) }
            }
        }
        let parts = Parts {
            base: parts.as_mut_ptr(),
            len: parts.len(),
        };
        self.run(parts.len, &|k| {
            // SAFETY: `run` calls each index once and returns only when every task is done, so
            // the `&mut` borrows are disjoint and end before `parts`' borrow does.
            let part = unsafe { parts.get(k) };
            f(k, part)
        });
    }
}

impl Drop for WorkerPool {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::Release);
        {
            let _guard = lock(&self.shared.sleepers);
            self.shared.wake.notify_all();
        }
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}
