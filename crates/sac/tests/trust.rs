//! The promises the README and ARCHITECTURE.md make about training, each checked where it can
//! break: byte-identical resume (fractional update ratio, mid-episode, wrapped replay, both
//! built-in envs, both variants, and the envs where things touch), the update schedule, the actor and target intervals, Polyak
//! averaging, termination without bootstrap, reward scale, fixed temperature, divergence
//! without panics, and the entropy target's default.

// Updates are compared one index at a time.
#![allow(clippy::needless_range_loop)]

mod common;

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use common::*;
use sacsim_envs::{
    BoxSpace, Env, EnvConfig, EnvError, EnvSnapshot, StepInfo, TimeLimit, WorkerPool,
    validate_action,
};
use sacsim_sac::*;

fn tempdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sacsim-trust-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Metrics rows with the clock-dependent columns zeroed, as bits.
#[derive(Default)]
struct Rows(Vec<Vec<u64>>);

impl Callback for Rows {
    fn on_log(&mut self, r: &LogRow) -> ControlFlow<()> {
        self.0.push(vec![
            r.step,
            r.updates,
            r.episodes,
            r.episode_return.to_bits(),
            r.episode_length.to_bits(),
            r.eval_return.to_bits(),
            r.critic_loss.to_bits(),
            r.actor_loss.to_bits(),
            r.alpha_loss.to_bits(),
            r.value_loss.to_bits(),
            r.alpha.to_bits(),
            r.entropy.to_bits(),
            r.q_mean.to_bits(),
        ]);
        ControlFlow::Continue(())
    }
}

/// Every file of a checkpoint folder, by name.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().into_string().unwrap(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

/// A small config of a built-in env: fractional update ratio, a replay buffer that wraps
/// before the split points, evaluations and log rows that fall between them.
fn small_builtin(env: &str, variant: Variant) -> SacConfig {
    let mut c = SacConfig::preset_of(env, variant).unwrap();
    c.hidden = vec![16, 16];
    c.batch_size = 32;
    c.buffer_size = 120;
    c.learning_starts = 40;
    c.total_steps = 240;
    c.updates_per_step = 0.1;
    c.eval_interval = 100;
    c.eval_episodes = 2;
    c.log_interval = 30;
    c.checkpoint_interval = 0;
    c
}

/// Training straight to the end and training to a split point, saving, loading (with another
/// thread count) and training on give byte-identical final checkpoints (weights, optimizer
/// moments, replay buffer, counters, generators, env states) and the same metrics rows. Ten
/// consecutive split points cover a whole cycle of the 0.1 update ratio; all of them are
/// mid-episode (Pendulum episodes last 200 steps, Reacher's 50, and no split is a multiple
/// of 50), after the buffer wrapped.
#[test]
fn resume_is_byte_identical_for_both_envs_and_variants() {
    for env in ["pendulum", "reacher"] {
        for variant in [Variant::Sac, Variant::SacV] {
            let c = small_builtin(env, variant);
            let run = |sac: &SacConfig| RunConfig {
                env: EnvConfig::id(env),
                sac: sac.clone(),
            };
            let label = format!("{env}-{}", variant.name());
            let straight_dir = tempdir(&format!("straight-{label}"));
            let mut straight = Trainer::new(run(&c), 2).unwrap();
            let mut straight_rows = Rows::default();
            straight.run(u64::MAX, &mut straight_rows).unwrap();
            let want = files(&straight.save_checkpoint(&straight_dir).unwrap());
            assert!(
                straight.buffer().len() == c.buffer_size,
                "the buffer wrapped"
            );
            for split in 151..=160 {
                let dir = tempdir(&format!("split-{label}-{split}"));
                let mut first = Trainer::new(run(&c), 2).unwrap();
                let mut rows = Rows::default();
                first.run(split, &mut rows).unwrap();
                assert_eq!(first.env_steps(), split);
                let ck = first.save_checkpoint(&dir).unwrap();
                drop(first);
                let mut resumed = Trainer::load_checkpoint(&ck, 1, None).unwrap();
                resumed.run(u64::MAX, &mut rows).unwrap();
                let got = files(&resumed.save_checkpoint(&dir).unwrap());
                assert_eq!(
                    got.iter().map(|f| &f.0).collect::<Vec<_>>(),
                    want.iter().map(|f| &f.0).collect::<Vec<_>>()
                );
                for (g, w) in got.iter().zip(&want) {
                    assert!(g.1 == w.1, "{label}, split at {split}: {} differs", g.0);
                }
                assert_eq!(
                    rows.0, straight_rows.0,
                    "{label}, split at {split}: metrics"
                );
                let _ = std::fs::remove_dir_all(&dir);
            }
            let _ = std::fs::remove_dir_all(&straight_dir);
        }
    }
}

/// The same promise for the envs where things touch (Pusher-v5, and the push task of
/// `push-arm7`): a checkpoint keeps rapier's history beyond the state (contact pairs and their
/// warm-start impulses, which the object resting on its table always has), so a run resumed
/// mid-episode, mid-contact, ends byte-identical to one never interrupted.
#[test]
fn resume_is_byte_identical_where_things_touch() {
    for env in ["pusher", "push-arm7"] {
        let c = small_builtin(env, Variant::Sac);
        let run = RunConfig {
            env: EnvConfig::id(env),
            sac: c.clone(),
        };
        let straight_dir = tempdir(&format!("straight-{env}"));
        let mut straight = Trainer::new(run.clone(), 2).unwrap();
        let mut straight_rows = Rows::default();
        straight.run(u64::MAX, &mut straight_rows).unwrap();
        let want = files(&straight.save_checkpoint(&straight_dir).unwrap());
        for split in [151, 163] {
            let dir = tempdir(&format!("split-{env}-{split}"));
            let mut first = Trainer::new(run.clone(), 2).unwrap();
            let mut rows = Rows::default();
            first.run(split, &mut rows).unwrap();
            let ck = first.save_checkpoint(&dir).unwrap();
            let state = std::fs::read_to_string(ck.join("state.json")).unwrap();
            assert!(
                state.contains("\"engine\""),
                "{env}: the checkpoint keeps the engine's history"
            );
            drop(first);
            let mut resumed = Trainer::load_checkpoint(&ck, 1, None).unwrap();
            resumed.run(u64::MAX, &mut rows).unwrap();
            let got = files(&resumed.save_checkpoint(&dir).unwrap());
            for (g, w) in got.iter().zip(&want) {
                assert!(g.1 == w.1, "{env}, split at {split}: {} differs", g.0);
            }
            assert_eq!(got.len(), want.len());
            assert_eq!(rows.0, straight_rows.0, "{env}, split at {split}: metrics");
            let _ = std::fs::remove_dir_all(&dir);
        }
        let _ = std::fs::remove_dir_all(&straight_dir);
    }
}

/// After `k` transitions past `learning_starts`, exactly `floor(k * updates_per_step)` updates
/// have run: for fractional ratios, ratios above 1, and several copies.
#[test]
fn the_update_schedule_is_exact() {
    let factory = point_factory(1.0);
    for (ratio, num_envs) in [(0.1, 1), (0.25, 1), (1.0, 1), (2.5, 1), (0.3, 3), (1.5, 4)] {
        let mut c = point_config();
        c.num_envs = num_envs;
        c.learning_starts = 100;
        c.updates_per_step = ratio;
        c.total_steps = 600;
        c.eval_interval = 0;
        let mut t = Trainer::with_factory(c, 1, &factory).unwrap();
        let n = num_envs as u64;
        let mut counted = 0u64;
        while !t.finished() {
            let next = t.env_steps() + n;
            t.run(next, &mut ()).unwrap();
            if t.env_steps() >= 100 {
                counted += n;
            }
            let want = (counted as f64 * ratio).floor() as u64;
            assert_eq!(
                t.agent().updates(),
                want,
                "ratio {ratio}, {num_envs} copies"
            );
        }
    }
    // 0.1 means one update every ten steps, from the tenth on.
    let mut c = point_config();
    c.num_envs = 1;
    c.learning_starts = 1;
    c.updates_per_step = 0.1;
    c.eval_interval = 0;
    let mut t = Trainer::with_factory(c, 1, &factory).unwrap();
    t.run(9, &mut ()).unwrap();
    assert_eq!(t.agent().updates(), 0);
    t.run(10, &mut ()).unwrap();
    assert_eq!(t.agent().updates(), 1);
    t.run(100, &mut ()).unwrap();
    assert_eq!(t.agent().updates(), 10);
}

fn agent_for(c: &SacConfig, od: usize, ad: usize) -> Agent {
    Agent::new(c, od, ad, std::sync::Arc::new(WorkerPool::new(2)))
}

/// A minibatch of `b` random transitions, with `terminated` set on every row if asked.
fn random_batch(b: usize, od: usize, ad: usize, seed: u64, terminated: bool) -> Batch {
    let mut rng = sacsim_envs::rng_from_seed(seed);
    let mut u = |lo: f64, hi: f64| sacsim_envs::uniform(&mut rng, lo, hi) as f32;
    let mut batch = Batch::new(b, od, ad);
    batch.obs.iter_mut().for_each(|x| *x = u(-1.0, 1.0));
    batch.next_obs.iter_mut().for_each(|x| *x = u(-1.0, 1.0));
    batch.action.iter_mut().for_each(|x| *x = u(-1.0, 1.0));
    batch.reward.iter_mut().for_each(|x| *x = u(-2.0, 0.0));
    batch
        .terminated
        .iter_mut()
        .for_each(|x| *x = if terminated { 1.0 } else { 0.0 });
    batch
}

fn bits(nets: &[Mlp], i: usize) -> Vec<u32> {
    nets[i].params.iter().map(|p| p.to_bits()).collect()
}

/// Network indices in [`Agent::networks`].
const ACTOR: usize = 0;
const CRITICS: [usize; 2] = [1, 2];
const TARGETS: [usize; 2] = [3, 4];

/// The actor (and temperature) move on every `actor_update_interval`-th update only, in both
/// variants, and the statistics say so.
#[test]
fn actor_moves_every_interval_in_both_variants() {
    for variant in [Variant::Sac, Variant::SacV] {
        let mut c = point_config();
        c.variant = variant;
        c.autotune = true;
        c.actor_update_interval = 3;
        let mut agent = agent_for(&c, 4, 2);
        let batch = random_batch(c.batch_size, 4, 2, 1, false);
        for k in 0..9u64 {
            let before = agent.networks();
            let alpha_before = agent.alpha();
            let stats = agent.update(&batch);
            let after = agent.networks();
            let moved = bits(&before, ACTOR) != bits(&after, ACTOR);
            assert_eq!(
                moved,
                k % 3 == 0,
                "{variant:?} update {k}: actor moved {moved}"
            );
            assert_eq!(stats.actor_updated, k % 3 == 0, "{variant:?} update {k}");
            assert_eq!(
                agent.alpha() != alpha_before,
                k % 3 == 0,
                "temperature, {k}"
            );
            // The critics learn on every update.
            assert_ne!(bits(&before, CRITICS[0]), bits(&after, CRITICS[0]));
        }
    }
}

/// The actor step leaves every critic and target weight as the critic step left it: two
/// agents that differ only in whether update 1 steps the actor end update 1 with bit-identical
/// critics.
#[test]
fn the_actor_step_leaves_the_critics_unchanged() {
    for variant in [Variant::Sac, Variant::SacV] {
        let mut c = point_config();
        c.variant = variant;
        let batch = random_batch(c.batch_size, 4, 2, 2, false);
        let mut every = agent_for(&c, 4, 2);
        c.actor_update_interval = 2;
        let mut other = agent_for(&c, 4, 2);
        for _ in 0..2 {
            every.update(&batch);
            other.update(&batch);
        }
        let (a, b) = (every.networks(), other.networks());
        assert_ne!(
            bits(&a, ACTOR),
            bits(&b, ACTOR),
            "update 1 stepped one actor"
        );
        for i in 1..a.len() {
            assert_eq!(bits(&a, i), bits(&b, i), "{variant:?}: {}", a[i].name());
        }
    }
}

/// Targets move on every `target_update_interval`-th update only, by exactly
/// `tau * net + (1 - tau) * target`, and otherwise lag.
#[test]
fn polyak_averaging_and_target_lag() {
    let mut c = point_config();
    c.target_update_interval = 2;
    c.tau = 0.05;
    let mut agent = agent_for(&c, 4, 2);
    let batch = random_batch(c.batch_size, 4, 2, 3, false);
    for k in 0..6u64 {
        let before = agent.networks();
        agent.update(&batch);
        let after = agent.networks();
        for (q, t) in CRITICS.into_iter().zip(TARGETS) {
            if k % 2 == 0 {
                for i in 0..after[t].params.len() {
                    let want = 0.05 * after[q].params[i] + (1.0 - 0.05) * before[t].params[i];
                    assert_eq!(after[t].params[i].to_bits(), want.to_bits(), "update {k}");
                }
            } else {
                assert_eq!(bits(&before, t), bits(&after, t), "target moved at {k}");
            }
            // A target lags its critic.
            assert_ne!(bits(&after, q), bits(&after, t));
        }
    }
    // The value variant's target value network likewise.
    c.variant = Variant::SacV;
    let mut agent = agent_for(&c, 4, 2);
    let (vf, vf_target) = (5, 6);
    for k in 0..4u64 {
        let before = agent.networks();
        agent.update(&batch);
        let after = agent.networks();
        assert_eq!(after[vf_target].name(), "vf_target");
        if k % 2 == 0 {
            for i in 0..after[vf].params.len() {
                let want = 0.05 * after[vf].params[i] + 0.95 * before[vf_target].params[i];
                assert_eq!(after[vf_target].params[i].to_bits(), want.to_bits());
            }
        } else {
            assert_eq!(bits(&before, vf_target), bits(&after, vf_target));
        }
    }
}

/// A terminated transition's target is its reward alone: on a batch where every row
/// terminated, the discount cannot matter, so updates with gamma 0.99 and 0 give the same bits.
/// On rows that did not terminate it does matter (the check can fail).
#[test]
fn terminated_transitions_do_not_bootstrap() {
    for variant in [Variant::Sac, Variant::SacV] {
        for terminated in [true, false] {
            let mut c = point_config();
            c.variant = variant;
            let batch = random_batch(c.batch_size, 4, 2, 4, terminated);
            let mut a = agent_for(&c, 4, 2);
            c.gamma = 0.0;
            let mut b = agent_for(&c, 4, 2);
            a.update(&batch);
            b.update(&batch);
            let same = bits(&a.networks(), CRITICS[0]) == bits(&b.networks(), CRITICS[0]);
            assert_eq!(same, terminated, "{variant:?}, terminated {terminated}");
        }
    }
}

/// A toy env that terminates after 5 steps (reward 1 each), with a 7-step time limit that it
/// never reaches: every 5th stored transition is terminated, with the terminal observation.
struct Terminating {
    t: usize,
    obs_space: BoxSpace,
    act_space: BoxSpace,
}

impl Env for Terminating {
    fn observation_space(&self) -> &BoxSpace {
        &self.obs_space
    }
    fn action_space(&self) -> &BoxSpace {
        &self.act_space
    }
    fn reward_terms(&self) -> &'static [&'static str] {
        &["reward_alive"]
    }
    fn reset_into(
        &mut self,
        _seed: Option<u64>,
        obs: &mut [f64],
    ) -> Result<(), sacsim_envs::EnvError> {
        self.t = 0;
        obs[0] = 0.0;
        Ok(())
    }
    fn step_into(
        &mut self,
        a: &[f64],
        obs: &mut [f64],
        terms: &mut [f64],
    ) -> Result<StepInfo, EnvError> {
        validate_action(&self.act_space, a)?;
        self.t += 1;
        obs[0] = self.t as f64;
        terms[0] = 1.0;
        Ok(StepInfo {
            reward: 1.0,
            terminated: self.t == 5,
            truncated: false,
            success: None,
        })
    }
    fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            state: vec![self.t as f64],
            rng: sacsim_envs::rng_from_seed(0),
            elapsed: 0,
            engine: None,
        }
    }
    fn restore(&mut self, s: &EnvSnapshot) -> Result<(), EnvError> {
        self.t = s.state[0] as usize;
        Ok(())
    }
}

fn terminating_factory() -> Result<Box<dyn Env>, EnvError> {
    Ok(Box::new(TimeLimit::new(
        Terminating {
            t: 0,
            obs_space: BoxSpace::uniform(1, 0.0, 10.0),
            act_space: BoxSpace::uniform(1, -1.0, 1.0),
        },
        7,
    )))
}

#[test]
fn a_terminating_env_stores_terminated_transitions_end_to_end() {
    let mut c = point_config();
    c.num_envs = 1;
    c.total_steps = 200;
    c.learning_starts = 50;
    c.batch_size = 16;
    c.eval_interval = 100;
    c.eval_episodes = 2;
    let mut t = Trainer::with_factory(c, 1, &terminating_factory).unwrap();
    t.run(u64::MAX, &mut ()).unwrap();
    let b = t.buffer();
    assert_eq!(b.len(), 200);
    for i in 0..b.len() {
        let tr = b.transition(i);
        let step_in_episode = i % 5 + 1;
        assert_eq!(tr.obs[0], (step_in_episode - 1) as f32, "row {i}");
        assert_eq!(
            tr.next_obs[0], step_in_episode as f32,
            "row {i}: the terminal obs"
        );
        assert_eq!(tr.terminated, step_in_episode == 5, "row {i}");
    }
    // Evaluations see 5-step episodes of return 5.
    let r = t.evaluate(2).unwrap();
    assert_eq!(r.returns, vec![5.0, 5.0]);
    assert_eq!(r.lengths, vec![5, 5]);
}

/// The ring buffer overwrites its oldest rows once full, and samples only stored rows.
#[test]
fn replay_wraps_around() {
    let mut b = ReplayBuffer::new(7, 1, 1);
    for k in 0..10 {
        b.add(&[k as f64], &[0.0], k as f64, &[k as f64 + 0.5], k == 9)
            .unwrap();
        assert_eq!(b.len(), (k + 1).min(7));
    }
    assert_eq!(b.cursor(), 3);
    let stored: Vec<f32> = (0..7).map(|i| b.transition(i).reward).collect();
    assert_eq!(stored, vec![7.0, 8.0, 9.0, 3.0, 4.0, 5.0, 6.0]);
    for i in 0..7 {
        let tr = b.transition(i);
        assert_eq!(tr.obs[0], tr.reward);
        assert_eq!(tr.next_obs[0], tr.reward + 0.5);
        assert_eq!(tr.terminated, tr.reward == 9.0);
    }
    let mut batch = Batch::new(500, 1, 1);
    let mut rng = sacsim_envs::rng_from_seed(1);
    b.sample_into(&mut batch, &mut rng);
    let mut seen = [false; 10];
    for r in &batch.reward {
        assert!((3.0..=9.0).contains(r), "sampled an overwritten row {r}");
        seen[*r as usize] = true;
    }
    assert!(
        seen[3..].iter().all(|&s| s),
        "every stored row is drawn: {seen:?}"
    );
}

/// `reward_scale` multiplies rewards in the Q target of both variants: scale 2 on rewards `r`
/// is the same update as scale 1 on rewards `2r`.
#[test]
fn reward_scale_scales_the_target_in_both_variants() {
    for variant in [Variant::Sac, Variant::SacV] {
        let mut c = point_config();
        c.variant = variant;
        let batch = random_batch(c.batch_size, 4, 2, 5, false);
        let mut doubled = batch.clone();
        doubled.reward.iter_mut().for_each(|r| *r *= 2.0);
        let mut plain = agent_for(&c, 4, 2);
        plain.update(&doubled);
        c.reward_scale = 2.0;
        let mut scaled = agent_for(&c, 4, 2);
        scaled.update(&batch);
        let mut unscaled = agent_for(&point_config_variant(variant), 4, 2);
        unscaled.update(&batch);
        let (p, s, u) = (plain.networks(), scaled.networks(), unscaled.networks());
        assert_eq!(bits(&p, CRITICS[0]), bits(&s, CRITICS[0]), "{variant:?}");
        assert_ne!(bits(&u, CRITICS[0]), bits(&s, CRITICS[0]), "{variant:?}");
    }
}

fn point_config_variant(variant: Variant) -> SacConfig {
    let mut c = point_config();
    c.variant = variant;
    c
}

/// With `autotune = false` the temperature stays exactly `alpha`; with it, it moves.
#[test]
fn fixed_temperature_stays_fixed() {
    for variant in [Variant::Sac, Variant::SacV] {
        let mut c = point_config_variant(variant);
        c.autotune = false;
        c.alpha = 0.2;
        let batch = random_batch(c.batch_size, 4, 2, 6, false);
        let mut agent = agent_for(&c, 4, 2);
        for _ in 0..20 {
            let s = agent.update(&batch);
            assert_eq!(s.alpha_loss, 0.0);
        }
        assert_eq!(agent.alpha(), (0.2f32.ln()).exp());
        c.autotune = true;
        let mut learned = agent_for(&c, 4, 2);
        for _ in 0..20 {
            learned.update(&batch);
        }
        assert_ne!(learned.alpha(), agent.alpha());
    }
}

/// The composed actor gradient (critic input gradient through the tanh-Gaussian head into the
/// actor) against central finite differences of the actor loss, on every actor parameter.
#[test]
fn composed_actor_gradient_matches_finite_differences() {
    let mut c = point_config();
    c.hidden = vec![8, 8];
    c.batch_size = 6;
    c.alpha = 0.3;
    let mut agent = agent_for(&c, 4, 2);
    // Train the critics a little so their action gradients are not those of initial weights.
    let batch = random_batch(c.batch_size, 4, 2, 7, false);
    for _ in 0..5 {
        agent.update(&batch);
    }
    let mut rng = sacsim_envs::rng_from_seed(8);
    let eps: Vec<f32> = (0..c.batch_size * 2)
        .map(|_| sacsim_envs::uniform(&mut rng, -1.5, 1.5) as f32)
        .collect();
    let obs = batch.obs.clone();
    let (_, grad) = agent.actor_loss_and_gradient(&obs, &eps);
    let h = 1e-3f32;
    let n = agent.actor_params_mut().len();
    assert_eq!(n, grad.len());
    let mut worst = 0.0f64;
    for i in 0..n {
        let p = agent.actor_params_mut()[i];
        agent.actor_params_mut()[i] = p + h;
        let (plus, _) = agent.actor_loss_and_gradient(&obs, &eps);
        agent.actor_params_mut()[i] = p - h;
        let (minus, _) = agent.actor_loss_and_gradient(&obs, &eps);
        agent.actor_params_mut()[i] = p;
        let fd = (plus as f64 - minus as f64) / (2.0 * h as f64);
        let an = grad[i] as f64;
        worst = worst.max((fd - an).abs());
        assert!(
            (fd - an).abs() <= 5e-4 + 2e-2 * an.abs(),
            "actor parameter {i}: finite difference {fd} vs analytic {an}"
        );
    }
    assert!(grad.iter().any(|g| g.abs() > 1e-3), "a gradient to check");
    eprintln!("composed actor gradient: {n} parameters, worst difference {worst:.2e}");
}

/// Huge rewards blow the networks up. Run once to find the step where training diverges, then
/// again with an evaluation due exactly at that step: the run ends in the typed divergence
/// error naming the step, the update and the quantity, never a panic, and the checkpoint
/// saved before stays the newest and loads.
#[test]
fn divergence_on_an_evaluation_step_is_an_error_not_a_panic() {
    let factory = point_factory(3e37);
    let mut c = point_config();
    c.total_steps = 3_000;
    c.learning_starts = 200;
    c.eval_interval = 0;
    let mut probe = Trainer::with_factory(c.clone(), 1, &factory).unwrap();
    let e = probe.run(u64::MAX, &mut ()).unwrap_err();
    let SacError::Diverged { step, .. } = e else {
        panic!("expected divergence, got {e}");
    };
    assert!(step >= 200, "diverged at {step}, before learning started");
    let dir = tempdir("diverge-eval");
    c.eval_interval = step;
    let mut t = Trainer::with_factory(c, 1, &factory).unwrap();
    t.run(100, &mut ()).unwrap();
    let ck = t.save_checkpoint(&dir).unwrap();
    let e = t.run(u64::MAX, &mut ()).unwrap_err();
    let msg = e.to_string();
    let SacError::Diverged {
        step: at,
        update,
        quantity,
    } = &e
    else {
        panic!("expected divergence, got {msg}");
    };
    assert_eq!(*at, step, "{msg}");
    assert!(*update > 0 && !quantity.is_empty(), "{msg}");
    assert!(msg.contains(&step.to_string()) && msg.contains(quantity.as_str()));
    // It keeps refusing, and the last good checkpoint stays.
    assert!(t.run(u64::MAX, &mut ()).is_err());
    assert!(t.save_checkpoint(&dir).is_err());
    assert_eq!(latest_checkpoint(&dir).unwrap().path, ck);
    assert_eq!(
        Trainer::load_checkpoint(&ck, 1, Some(&factory))
            .unwrap()
            .env_steps(),
        100
    );
}

/// An actor with a non-finite parameter makes evaluation return the divergence error.
#[test]
fn evaluating_a_broken_policy_is_an_error() {
    let factory = point_factory(1.0);
    let mut t = Trainer::with_factory(point_config(), 1, &factory).unwrap();
    // (One NaN weight of a hidden layer can vanish in a ReLU; a NaN output layer cannot.)
    t.agent_mut().actor_params_mut().fill(f32::NAN);
    let e = t.evaluate(3).unwrap_err();
    assert!(matches!(e, SacError::Diverged { .. }), "{e}");
    assert!(e.to_string().contains("policy action"), "{e}");
}

/// A 3-d action space: `target_entropy = auto` resolves to -3, and the resolved number is what
/// the trainer's config (and so a run folder's config.toml) holds.
#[test]
fn target_entropy_defaults_to_minus_the_action_dimension() {
    struct Three(BoxSpace, BoxSpace);
    impl Env for Three {
        fn observation_space(&self) -> &BoxSpace {
            &self.0
        }
        fn action_space(&self) -> &BoxSpace {
            &self.1
        }
        fn reward_terms(&self) -> &'static [&'static str] {
            &["reward"]
        }
        fn reset_into(
            &mut self,
            _seed: Option<u64>,
            obs: &mut [f64],
        ) -> Result<(), sacsim_envs::EnvError> {
            obs.fill(0.0);
            Ok(())
        }
        fn step_into(
            &mut self,
            a: &[f64],
            obs: &mut [f64],
            terms: &mut [f64],
        ) -> Result<StepInfo, EnvError> {
            validate_action(&self.1, a)?;
            obs.copy_from_slice(&a[..2]);
            terms[0] = -a.iter().map(|x| x * x).sum::<f64>();
            Ok(StepInfo {
                reward: terms[0],
                terminated: false,
                truncated: false,
                success: None,
            })
        }
        fn snapshot(&self) -> EnvSnapshot {
            EnvSnapshot {
                state: vec![],
                rng: sacsim_envs::rng_from_seed(0),
                elapsed: 0,
                engine: None,
            }
        }
        fn restore(&mut self, _s: &EnvSnapshot) -> Result<(), EnvError> {
            Ok(())
        }
    }
    let factory = || {
        Ok(Box::new(TimeLimit::new(
            Three(
                BoxSpace::uniform(2, -1.0, 1.0),
                BoxSpace::uniform(3, -1.0, 1.0),
            ),
            10,
        )) as Box<dyn Env>)
    };
    let c = point_config();
    assert_eq!(c.target_entropy, TargetEntropy::Auto);
    assert!(c.to_toml().contains("target_entropy = \"auto\""));
    let mut t = Trainer::with_factory(c.clone(), 1, &factory).unwrap();
    assert_eq!(t.config().target_entropy, TargetEntropy::Value(-3.0));
    assert!(t.config().to_toml().contains("target_entropy = -3.0"));
    t.run(400, &mut ()).unwrap();
    // A number given is kept; "auto" and numbers parse from --set.
    let mut d = c.clone();
    d.set("target_entropy", "-1.5").unwrap();
    assert_eq!(d.target_entropy, TargetEntropy::Value(-1.5));
    let t = Trainer::with_factory(d.clone(), 1, &factory).unwrap();
    assert_eq!(t.config().target_entropy, TargetEntropy::Value(-1.5));
    d.set("target_entropy", "auto").unwrap();
    assert_eq!(d.target_entropy, TargetEntropy::Auto);
    let e = d.set("target_entropy", "lots").unwrap_err().to_string();
    assert!(e.contains("target_entropy") && e.contains("auto"), "{e}");
    // The presets of both built-in envs default to auto.
    for env in ["pendulum", "reacher"] {
        assert_eq!(
            SacConfig::preset_of(env, Variant::Sac)
                .unwrap()
                .target_entropy,
            TargetEntropy::Auto,
            "{env}"
        );
    }
}

/// An old config's `policy_frequency` reads as `actor_update_interval`.
#[test]
fn old_policy_frequency_key_still_loads() {
    let mut c = point_config();
    c.merge_toml("policy_frequency = 4\n", "old.toml").unwrap();
    assert_eq!(c.actor_update_interval, 4);
    c.set("policy_frequency", "2").unwrap();
    assert_eq!(c.actor_update_interval, 2);
    let e = c.set("actor_update_interval", "0");
    assert!(e.is_ok());
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("actor_update_interval"), "{e}");
}

/// Actions in `[-1, 1]` map to asymmetric bounds per dimension.
#[test]
fn scale_actions_maps_to_asymmetric_bounds() {
    let low = [-1.0, 0.0, -10.0];
    let high = [3.0, 10.0, -2.0];
    let norm = [
        -1.0f32, -1.0, -1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.5, -0.5, 0.25,
    ];
    let mut out = [0.0; 12];
    scale_actions(&norm, &low, &high, &mut out);
    assert_eq!(
        out,
        [
            -1.0, 0.0, -10.0, 3.0, 10.0, -2.0, 1.0, 5.0, -6.0, 2.0, 2.5, -5.0
        ]
    );
}

/// The `sac-v` preset is the seed formulation: fixed temperature 1 with a reward scale, and its
/// own tau; the `sac` preset learns the temperature.
#[test]
fn sac_v_preset_is_the_original_formulation() {
    for env in ["pendulum", "reacher"] {
        let v = SacConfig::preset_of(env, Variant::SacV).unwrap();
        assert_eq!(v.variant, Variant::SacV);
        assert!(!v.autotune);
        assert_eq!(v.alpha, 1.0);
        assert_eq!(v.tau, 0.01);
        assert!(v.reward_scale > 1.0);
        let s = SacConfig::preset_of(env, Variant::Sac).unwrap();
        assert!(s.autotune && s.reward_scale == 1.0 && s.tau == 0.005);
    }
    assert_eq!(
        variant_override(["batch_size=3", "variant=sac-v"]).unwrap(),
        Some(Variant::SacV)
    );
}
