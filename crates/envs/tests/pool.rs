//! The worker pool: every task runs once (with its own part, for `run_each`); under panicking
//! tasks the caller waits for every worker to leave the job before unwinding, a worker's panic
//! reaches the caller, and the pool keeps working.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use sacsim_envs::WorkerPool;

const TASKS: usize = 16;

/// Runs `body` on its own thread; fails the test if it has not returned within 30 s (a hang).
fn within_30s<T: Send + 'static>(body: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(body());
    });
    match rx.recv_timeout(Duration::from_secs(30)) {
        Ok(v) => v,
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("the pool hung: no return within 30 s"),
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            panic!("the pool panicked outside the task (see above) instead of re-raising it")
        }
    }
}

/// `run` with tasks that panic on threads chosen by `panics_here(is_caller)`; returns whether
/// `run` panicked, the panic message, and how many tasks had finished when `run` returned.
/// Asserts that no task was still running when `run` returned.
fn run_with_panics(pool: &WorkerPool, panics_here: fn(bool) -> bool) -> (bool, String, usize) {
    let caller = std::thread::current().id();
    let started = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    // A value on the caller's stack that every task reads: it must outlive every task.
    let on_stack = vec![1u64; 1024];
    let result = catch_unwind(AssertUnwindSafe(|| {
        pool.run(TASKS, &|_| {
            let is_caller = std::thread::current().id() == caller;
            if panics_here(is_caller) {
                std::thread::sleep(Duration::from_millis(3));
                panic!("task panicked on purpose");
            }
            started.fetch_add(1, Ordering::SeqCst);
            std::thread::sleep(Duration::from_millis(3));
            assert_eq!(on_stack.iter().sum::<u64>(), 1024);
            finished.fetch_add(1, Ordering::SeqCst);
        });
    }));
    let done_at_return = finished.load(Ordering::SeqCst);
    assert_eq!(
        started.load(Ordering::SeqCst),
        done_at_return,
        "run returned while a task was still running"
    );
    let message = match &result {
        Err(p) => p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_default(),
        Ok(()) => String::new(),
    };
    (result.is_err(), message, done_at_return)
}

#[test]
fn a_panic_on_the_caller_waits_for_the_workers_then_unwinds() {
    let (panicked, message, done) = within_30s(|| {
        let pool = WorkerPool::new(2);
        let r = run_with_panics(&pool, |is_caller| is_caller);
        // The pool is still usable.
        let count = AtomicUsize::new(0);
        pool.run(TASKS, &|_| {
            count.fetch_add(1, Ordering::SeqCst);
        });
        assert_eq!(count.load(Ordering::SeqCst), TASKS);
        r
    });
    assert!(panicked, "the caller's panic must reach the caller");
    assert_eq!(message, "task panicked on purpose");
    // Every task that did not panic had finished before run unwound: the caller's tasks
    // panicked, the worker's all ran.
    assert!(done > 0, "the worker ran no task");
    assert!(done < TASKS, "the caller ran no task");
}

#[test]
fn a_panic_on_a_worker_reaches_the_caller_without_a_hang() {
    let (panicked, message, done) = within_30s(|| {
        let pool = WorkerPool::new(2);
        let r = run_with_panics(&pool, |is_caller| !is_caller);
        let count = AtomicUsize::new(0);
        pool.run(TASKS, &|_| {
            count.fetch_add(1, Ordering::SeqCst);
        });
        assert_eq!(count.load(Ordering::SeqCst), TASKS);
        r
    });
    assert!(panicked, "the worker's panic must reach the caller");
    assert_eq!(message, "task panicked on purpose");
    assert!(done > 0 && done < TASKS, "{done} tasks finished");
}

#[test]
fn every_task_runs_exactly_once_for_every_thread_count() {
    for threads in 1..=4 {
        let pool = WorkerPool::new(threads);
        for tasks in [0, 1, 2, 7, 64] {
            let hits: Vec<AtomicUsize> = (0..tasks).map(|_| AtomicUsize::new(0)).collect();
            pool.run(tasks, &|i| {
                hits[i].fetch_add(1, Ordering::SeqCst);
            });
            assert!(hits.iter().all(|h| h.load(Ordering::SeqCst) == 1));
        }
    }
}

#[test]
fn run_each_hands_every_task_its_own_part_once() {
    within_30s(|| {
        for threads in 1..=3 {
            let pool = WorkerPool::new(threads);
            for round in 0..200usize {
                let mut parts: Vec<(usize, u32)> = (0..TASKS).map(|i| (i * 7, 0)).collect();
                pool.run_each(&mut parts, &|k, part| {
                    assert_eq!(part.0, k * 7, "task {k} got another task's part");
                    part.0 += round;
                    part.1 += 1;
                });
                for (k, part) in parts.iter().enumerate() {
                    assert_eq!(
                        *part,
                        (k * 7 + round, 1),
                        "{threads} threads, round {round}"
                    );
                }
            }
            // A panic in one part reaches the caller, and the pool keeps working.
            let mut parts = [0u32; TASKS];
            let caught = catch_unwind(AssertUnwindSafe(|| {
                pool.run_each(&mut parts, &|k, p| {
                    *p = 1;
                    assert!(k != 5, "part 5 fails");
                })
            }));
            assert!(caught.is_err(), "{threads} threads: the panic was lost");
            assert_eq!(parts[5], 1, "{threads} threads: part 5 was not handed out");
            pool.run_each(&mut parts, &|k, p| *p = k as u32);
            assert!(parts.iter().enumerate().all(|(k, &p)| p == k as u32));
        }
    });
}
