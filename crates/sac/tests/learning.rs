//! The trainer learns, deterministically, and resumes bit-identically.

mod common;

use std::ops::ControlFlow;

use common::*;
use sacsim_sac::*;

#[derive(Default)]
struct Record {
    evals: Vec<f64>,
    rows: Vec<LogRow>,
}

impl Callback for Record {
    fn on_eval(&mut self, r: &EvalResult) -> ControlFlow<()> {
        self.evals.push(r.mean());
        ControlFlow::Continue(())
    }
    fn on_log(&mut self, row: &LogRow) -> ControlFlow<()> {
        self.rows.push(row.clone());
        ControlFlow::Continue(())
    }
}

fn train(config: &SacConfig, threads: usize) -> (Trainer, Record) {
    let factory = point_factory(1.0);
    let mut t = Trainer::with_factory(config.clone(), threads, &factory).unwrap();
    let mut rec = Record::default();
    t.run(u64::MAX, &mut rec).unwrap();
    (t, rec)
}

fn weight_bits(t: &Trainer) -> Vec<u32> {
    t.agent()
        .networks()
        .iter()
        .flat_map(|n| n.params.iter().map(|p| p.to_bits()))
        .chain(std::iter::once(t.agent().alpha().to_bits()))
        .collect()
}

/// Twin-Q SAC solves the point task in seconds: a random policy scores about -15, moving
/// straight to the target about -5.
#[test]
fn sac_learns_the_point_task() {
    let (t, rec) = train(&point_config(), 2);
    let last = *rec.evals.last().unwrap();
    eprintln!("point task evals: {:?}", rec.evals);
    assert!(last > -7.0, "final eval {last}");
    let early = t.agent().updates();
    assert!(early > 2_000, "updates {early}");
}

/// The value-network variant learns it too.
#[test]
fn sac_v_learns_the_point_task() {
    let mut c = point_config();
    c.variant = Variant::SacV;
    c.autotune = false;
    c.alpha = 0.05;
    let (_, rec) = train(&c, 2);
    eprintln!("point task evals (sac-v): {:?}", rec.evals);
    assert!(*rec.evals.last().unwrap() > -7.0, "{:?}", rec.evals);
}

/// Same config and seed: bit-identical weights and metrics with 1 and 2 threads.
#[test]
fn training_is_bit_identical_across_thread_counts() {
    let mut c = point_config();
    c.total_steps = 800;
    c.num_envs = 3;
    for variant in [Variant::Sac, Variant::SacV] {
        c.variant = variant;
        let (a, ra) = train(&c, 1);
        let (b, rb) = train(&c, 2);
        assert_eq!(weight_bits(&a), weight_bits(&b), "{variant:?}");
        assert_eq!(ra.evals, rb.evals);
        let strip = |r: &Record| {
            r.rows
                .iter()
                .map(|x| {
                    (
                        x.step,
                        x.critic_loss.to_bits(),
                        x.actor_loss.to_bits(),
                        x.episode_return.to_bits(),
                    )
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(strip(&ra), strip(&rb));
        // And a different seed really differs.
        let mut d = c.clone();
        d.seed = 1;
        let (e, _) = train(&d, 2);
        assert_ne!(weight_bits(&a), weight_bits(&e));
    }
}

/// Training N steps straight equals training N/2, checkpointing, loading and training N/2.
#[test]
fn resume_from_checkpoint_is_bit_identical() {
    let mut c = point_config();
    c.total_steps = 1_200;
    c.num_envs = 3;
    for variant in [Variant::Sac, Variant::SacV] {
        c.variant = variant;
        let (straight, _) = train(&c, 2);
        let dir = tempdir(&format!("resume-{}", variant.name()));
        let factory = point_factory(1.0);
        let mut first = Trainer::with_factory(c.clone(), 2, &factory).unwrap();
        first.run(600, &mut ()).unwrap();
        let saved = first.save_checkpoint(&dir).unwrap();
        drop(first);
        let mut resumed = Trainer::load_checkpoint(&saved, 1, Some(&factory)).unwrap();
        assert_eq!(resumed.env_steps(), 600);
        resumed.run(u64::MAX, &mut ()).unwrap();
        assert_eq!(weight_bits(&straight), weight_bits(&resumed), "{variant:?}");
        assert_eq!(straight.buffer(), resumed.buffer());
    }
}

pub fn tempdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("sacsim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
