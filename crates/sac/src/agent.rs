//! The SAC learner: networks, optimizers and the update of both variants.

use std::sync::Arc;

use sacsim_envs::WorkerPool;

use crate::losses::{actor_loss, alpha_loss, bellman_target, mse, soft_value};
use crate::phases::{Phase, PhaseClock};
use crate::policy::{LogStdBounds, PolicySample, deterministic_action, fill_normal};
use crate::tensors::{TensorsIn, TensorsOut};
use crate::trained::TrainedNet;
use crate::{Adam, AdamConfig, Batch, Mlp, MlpWorkspace, SacConfig, SacError, SimRng, Variant};

/// Averages of one update's quantities, reported to the metrics callback.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UpdateStats {
    /// Sum of the two critics' mean squared errors.
    pub critic_loss: f32,
    /// Actor loss (the last actor update's).
    pub actor_loss: f32,
    /// Temperature loss.
    pub alpha_loss: f32,
    /// Value-network loss (value variant only).
    pub value_loss: f32,
    /// Temperature after the update.
    pub alpha: f32,
    /// Entropy estimate `-mean(log_prob)` of the policy on the minibatch.
    pub entropy: f32,
    /// Mean of both critics on the minibatch.
    pub q_mean: f32,
    /// Whether this update stepped the actor (and the temperature): every
    /// `actor_update_interval`-th update. The actor's statistics are zero when it did not.
    pub actor_updated: bool,
    /// The first network whose optimizer step left a parameter infinite or NaN, if any.
    pub non_finite: Option<&'static str>,
}

/// One Q network (with its target) and its minibatch buffers; each critic's work is one task.
#[derive(Debug)]
pub(crate) struct Critic {
    unit: TrainedNet,
    /// Q(s, a) on the minibatch.
    q: Vec<f32>,
    /// Q(s, a~) for the actor loss.
    q_pi: Vec<f32>,
    /// Target Q(s', a').
    q_next: Vec<f32>,
    dq: Vec<f32>,
    /// The actor loss's gradient with respect to this critic's action input (at `s_pi`),
    /// `batch x act_dim`.
    d_action: Vec<f32>,
    loss: f32,
}

impl Critic {
    fn new(
        name: &str,
        sizes: &[usize],
        act_dim: usize,
        batch: usize,
        adam: AdamConfig,
        rng: &mut SimRng,
    ) -> Self {
        Critic {
            unit: TrainedNet::new(name, sizes, batch, adam, true, rng),
            q: vec![0.0; batch],
            q_pi: vec![0.0; batch],
            q_next: vec![0.0; batch],
            dq: vec![0.0; batch],
            d_action: vec![0.0; batch * act_dim],
            loss: 0.0,
        }
    }

    /// Forward on `x`, regress toward `y` with a mean squared error (times `weight`), step Adam.
    fn regress(&mut self, x: &[f32], y: &[f32], batch: usize, weight: f32) {
        self.q.copy_from_slice(self.unit.forward(x, batch));
        self.loss = mse(&self.q, y, weight, &mut self.dq);
        self.unit.backward(x, batch, &self.dq, None);
        self.unit.step();
    }

    /// `Q(s, a~)` at `s_pi` into `q_pi` (the forward the actor's input gradient goes back through).
    fn q_at_policy(&mut self, s_pi: &[f32], batch: usize) {
        self.q_pi.copy_from_slice(self.unit.forward(s_pi, batch));
    }

    /// The actor loss's gradient `d_q` back to this critic's action input at `s_pi` (its last
    /// `act_dim` columns; the observation's are never needed), after [`Critic::q_at_policy`].
    fn policy_input_gradient(&mut self, s_pi: &[f32], batch: usize, d_q: &[f32]) {
        let inputs = self.unit.net.inputs();
        let act_dim = self.d_action.len() / self.q.len();
        self.unit.input_gradient(
            s_pi,
            batch,
            &d_q[..batch],
            inputs - act_dim..inputs,
            &mut self.d_action[..batch * act_dim],
        );
    }
}

/// The state-value network of the value variant (with its target) and its minibatch buffers.
#[derive(Debug)]
pub(crate) struct ValueNet {
    unit: TrainedNet,
    v: Vec<f32>,
    v_next: Vec<f32>,
    dv: Vec<f32>,
    loss: f32,
}

/// The work of one task of the value variant: a critic's or the value network's.
enum Part<'a> {
    Critic(&'a mut Critic),
    Value(&'a mut ValueNet),
}

/// The rows `start..start + rows` of the minibatch's actor pass on `s`: their workspace and
/// their share of the actor's gradient. The update splits the actor's pass into two such blocks
/// whatever the thread count, and adds their gradients in a fixed order.
#[derive(Debug)]
struct RowBlock {
    start: usize,
    rows: usize,
    ws: MlpWorkspace,
    grads: Vec<f32>,
}

impl RowBlock {
    /// The two blocks of a `batch`-row minibatch (the first takes the odd row).
    fn split(net: &Mlp, batch: usize) -> [RowBlock; 2] {
        let first = batch.div_ceil(2);
        [(0, first), (first, batch - first)].map(|(start, rows)| RowBlock {
            start,
            rows,
            ws: net.workspace(rows),
            grads: vec![0.0; net.params.len()],
        })
    }

    /// This block's rows of a `width`-column row-major matrix.
    fn of<'a>(&self, m: &'a [f32], width: usize) -> &'a [f32] {
        &m[self.start * width..(self.start + self.rows) * width]
    }
}

/// One actor pass on its own task: `rows` rows of `x` into `ws`.
struct ActorPass<'a> {
    x: &'a [f32],
    rows: usize,
    ws: &'a mut MlpWorkspace,
}

/// What one update does, decided before it starts.
#[derive(Debug, Clone, Copy)]
struct Plan {
    /// Minibatch rows.
    b: usize,
    /// The temperature at the start of the update.
    alpha: f32,
    /// Whether the actor (and the temperature) step in this update.
    actor: bool,
    /// Whether the targets move toward their networks in this update.
    target: bool,
}

/// The SAC learner: actor, twin critics (and the value network of the value variant),
/// temperature, their optimizers, and preallocated buffers for one minibatch size.
///
/// Critic work runs as two tasks on a [`WorkerPool`] (one per critic, plus the value network's
/// in the value variant); the split is fixed, so the result is the same for any thread count.
///
/// One update follows one skeleton ([`Agent::update`]) for both variants: sample the policy,
/// fit the critics (the variant's own targets and task sets), step the actor and the
/// temperature, move the targets.
pub struct Agent {
    config: SacConfig,
    obs_dim: usize,
    act_dim: usize,
    /// The actor; its gradient is the sum of its two row blocks'.
    actor: TrainedNet,
    /// The actor's pass on `s` in two fixed row blocks, one task each (forward and backward).
    actor_rows: [RowBlock; 2],
    /// The actor's pass on `s'` (for the target of the twin-Q variant).
    actor_ws_next: MlpWorkspace,
    /// The actor's output on `s`, both row blocks gathered.
    pi_out: Vec<f32>,
    critics: [Critic; 2],
    value: Option<ValueNet>,
    log_alpha: f32,
    alpha_adam: Adam,
    pub(crate) rng: SimRng,
    pool: Arc<WorkerPool>,
    updates: u64,
    /// Time per phase (empty without the `phase-timing` feature).
    clock: PhaseClock,
    // Minibatch buffers.
    eps: Vec<f32>,
    sample_next: PolicySample,
    sample_pi: PolicySample,
    sa: Vec<f32>,
    s_pi: Vec<f32>,
    s2a2: Vec<f32>,
    y: Vec<f32>,
    v_target: Vec<f32>,
    d_q: [Vec<f32>; 2],
    d_log_prob: Vec<f32>,
    d_action: Vec<f32>,
    d_out: Vec<f32>,
    // Acting buffers (grown on demand, outside the update).
    act_ws: MlpWorkspace,
    act_obs: Vec<f32>,
    act_sample: PolicySample,
    act_eps: Vec<f32>,
}

/// The agent's state that is not a tensor: counters, the temperature's optimizer and the
/// generator, as `state.json` keeps them.
#[derive(Debug, Clone)]
pub(crate) struct AgentCounters {
    pub updates: u64,
    pub log_alpha: f32,
    /// The temperature's Adam moments `[m, v]`.
    pub alpha_adam: [f32; 2],
    pub alpha_adam_steps: u64,
    pub rng: SimRng,
}

impl std::fmt::Debug for Agent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Agent")
            .field("variant", &self.config.variant)
            .field("obs_dim", &self.obs_dim)
            .field("act_dim", &self.act_dim)
            .field("updates", &self.updates)
            .finish()
    }
}

fn concat_rows(a: &[f32], a_dim: usize, b: &[f32], b_dim: usize, out: &mut [f32]) {
    let w = a_dim + b_dim;
    for (i, row) in out.chunks_exact_mut(w).enumerate() {
        row[..a_dim].copy_from_slice(&a[i * a_dim..(i + 1) * a_dim]);
        row[a_dim..].copy_from_slice(&b[i * b_dim..(i + 1) * b_dim]);
    }
}

impl Agent {
    /// A fresh learner for `obs_dim`-d observations and `act_dim`-d actions, its networks
    /// initialised from `config.seed`, its critic work on `pool`.
    pub fn new(config: &SacConfig, obs_dim: usize, act_dim: usize, pool: Arc<WorkerPool>) -> Self {
        let mut rng = sacsim_envs::rng_from_seed(sacsim_envs::derive_seed(config.seed, 1 << 32));
        let b = config.batch_size;
        let h = &config.hidden;
        let sizes = |input: usize, output: usize| -> Vec<usize> {
            std::iter::once(input)
                .chain(h.iter().copied())
                .chain(std::iter::once(output))
                .collect()
        };
        let adam = |lr: f64| AdamConfig {
            lr: lr as f32,
            beta1: config.adam_beta1 as f32,
            beta2: config.adam_beta2 as f32,
            eps: config.adam_eps as f32,
        };
        // Initialised in this order from one generator: actor, qf1, qf2, vf.
        // The actor's passes on `s` run in its row blocks (its own workspace stays empty).
        let actor = TrainedNet::new(
            "actor",
            &sizes(obs_dim, 2 * act_dim),
            0,
            adam(config.actor_lr),
            false,
            &mut rng,
        );
        let critic_sizes = sizes(obs_dim + act_dim, 1);
        let critic_lr = adam(config.critic_lr);
        let qf1 = Critic::new("qf1", &critic_sizes, act_dim, b, critic_lr, &mut rng);
        let qf2 = Critic::new("qf2", &critic_sizes, act_dim, b, critic_lr, &mut rng);
        let value = (config.variant == Variant::SacV).then(|| ValueNet {
            unit: TrainedNet::new("vf", &sizes(obs_dim, 1), b, critic_lr, true, &mut rng),
            v: vec![0.0; b],
            v_next: vec![0.0; b],
            dv: vec![0.0; b],
            loss: 0.0,
        });
        Agent {
            obs_dim,
            act_dim,
            actor_rows: RowBlock::split(&actor.net, b),
            actor_ws_next: actor.net.workspace(b),
            pi_out: vec![0.0; b * 2 * act_dim],
            act_ws: actor.net.workspace(1),
            act_obs: vec![0.0; obs_dim],
            act_sample: PolicySample::new(act_dim, 1),
            act_eps: vec![0.0; act_dim],
            actor,
            critics: [qf1, qf2],
            value,
            log_alpha: (config.alpha as f32).ln(),
            alpha_adam: Adam::new(adam(config.alpha_lr), 1),
            rng,
            pool,
            updates: 0,
            clock: PhaseClock::start(),
            eps: vec![0.0; 2 * b * act_dim],
            sample_next: PolicySample::new(act_dim, b),
            sample_pi: PolicySample::new(act_dim, b),
            sa: vec![0.0; b * (obs_dim + act_dim)],
            s_pi: vec![0.0; b * (obs_dim + act_dim)],
            s2a2: vec![0.0; b * (obs_dim + act_dim)],
            y: vec![0.0; b],
            v_target: vec![0.0; b],
            d_q: [vec![0.0; b], vec![0.0; b]],
            d_log_prob: vec![0.0; b],
            d_action: vec![0.0; b * act_dim],
            d_out: vec![0.0; b * 2 * act_dim],
            config: config.clone(),
        }
    }

    /// The temperature.
    pub fn alpha(&self) -> f32 {
        self.log_alpha.exp()
    }

    /// Gradient updates done.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The actor network.
    pub fn actor(&self) -> &Mlp {
        &self.actor.net
    }

    fn bounds(&self) -> LogStdBounds {
        LogStdBounds {
            min: self.config.log_std_min as f32,
            max: self.config.log_std_max as f32,
        }
    }

    fn ensure_act_capacity(&mut self, rows: usize) {
        if self.act_obs.len() < rows * self.obs_dim {
            self.act_ws = self.actor.net.workspace(rows);
            self.act_obs = vec![0.0; rows * self.obs_dim];
            self.act_sample = PolicySample::new(self.act_dim, rows);
            self.act_eps = vec![0.0; rows * self.act_dim];
        }
    }

    /// Policy actions in `[-1, 1]` for `rows` observations: sampled (with the agent's generator)
    /// or deterministic (`tanh` of the mean).
    pub fn act(&mut self, obs: &[f64], rows: usize, deterministic: bool, action: &mut [f32]) {
        self.ensure_act_capacity(rows);
        for (d, s) in self.act_obs.iter_mut().zip(obs) {
            *d = *s as f32;
        }
        let a = self.act_dim;
        let bounds = self.bounds();
        let out =
            self.actor
                .net
                .forward(&self.act_obs[..rows * self.obs_dim], rows, &mut self.act_ws);
        if deterministic {
            deterministic_action(out, a, rows, action);
        } else {
            let eps = &mut self.act_eps[..rows * a];
            fill_normal(&mut self.rng, eps);
            self.act_sample.sample(out, eps, rows, bounds);
            action[..rows * a].copy_from_slice(&self.act_sample.action[..rows * a]);
        }
    }

    /// Uniform random actions in `[-1, 1]` from the agent's generator.
    pub fn random_actions(&mut self, action: &mut [f32]) {
        for a in action.iter_mut() {
            *a = sacsim_envs::uniform(&mut self.rng, -1.0, 1.0) as f32;
        }
    }

    /// One gradient update on `batch`, the same skeleton for both variants: sample the policy,
    /// fit the critics toward the variant's targets, step the actor and the temperature (every
    /// `actor_update_interval`-th update), move the targets (every `target_update_interval`-th).
    pub fn update(&mut self, batch: &Batch) -> UpdateStats {
        let plan = Plan {
            b: batch.size,
            alpha: self.alpha(),
            actor: self
                .updates
                .is_multiple_of(self.config.actor_update_interval),
            target: self
                .updates
                .is_multiple_of(self.config.target_update_interval),
        };
        let mut stats = UpdateStats::default();
        self.clock = PhaseClock::start();
        self.sample_policy(batch, plan);
        match self.config.variant {
            Variant::Sac => self.fit_twin_q(batch, plan, &mut stats),
            Variant::SacV => self.fit_with_value(batch, plan, &mut stats),
        }
        self.critic_stats(plan.b, &mut stats);
        if plan.actor {
            self.actor_step(&batch.obs, plan.b, &mut stats);
            self.temperature_step(plan.b, &mut stats);
            self.clock.mark(Phase::ActorStep);
        }
        stats.actor_updated = plan.actor;
        if plan.target {
            self.move_targets();
            self.clock.mark(Phase::TargetUpdate);
        }
        self.updates += 1;
        stats.alpha = self.alpha();
        stats
    }

    /// The actor's forward passes and samples: `a~ ~ pi(.|s)` in both variants, and
    /// `a' ~ pi(.|s')` for the twin-Q target; the critics' input rows.
    fn sample_policy(&mut self, batch: &Batch, plan: Plan) {
        let b = plan.b;
        let (od, ad) = (self.obs_dim, self.act_dim);
        let bounds = self.bounds();
        let twin_q = self.config.variant == Variant::Sac;
        let noise = if twin_q { 2 * b * ad } else { b * ad };
        fill_normal(&mut self.rng, &mut self.eps[..noise]);
        // The actor's parameters do not change before the actor step.
        self.actor_forward(&batch.obs, twin_q.then_some(&batch.next_obs[..]), b);
        self.clock.mark(Phase::ActorForward);
        if twin_q {
            let (eps_next, eps_pi) = self.eps[..2 * b * ad].split_at(b * ad);
            self.sample_next.sample(
                self.actor.net.output(b, &self.actor_ws_next),
                eps_next,
                b,
                bounds,
            );
            self.sample_pi.sample(&self.pi_out, eps_pi, b, bounds);
            concat_rows(
                &batch.next_obs,
                od,
                &self.sample_next.action,
                ad,
                &mut self.s2a2,
            );
        } else {
            self.sample_pi
                .sample(&self.pi_out, &self.eps[..b * ad], b, bounds);
        }
        concat_rows(&batch.obs, od, &batch.action, ad, &mut self.sa);
        concat_rows(&batch.obs, od, &self.sample_pi.action, ad, &mut self.s_pi);
        self.clock.mark(Phase::Sample);
    }

    /// The actor's forward on `obs` in its two row blocks (into `pi_out`), and on `next_obs`
    /// when given, all as tasks of one pool call.
    fn actor_forward(&mut self, obs: &[f32], next_obs: Option<&[f32]>, b: usize) {
        let od = self.obs_dim;
        let [r0, r1] = &mut self.actor_rows;
        let blocks = [
            ActorPass {
                x: r0.of(obs, od),
                rows: r0.rows,
                ws: &mut r0.ws,
            },
            ActorPass {
                x: r1.of(obs, od),
                rows: r1.rows,
                ws: &mut r1.ws,
            },
        ];
        let next = next_obs.map(|x| ActorPass {
            x,
            rows: b,
            ws: &mut self.actor_ws_next,
        });
        let net = &self.actor.net;
        let run = |_: usize, p: &mut ActorPass| {
            net.forward(p.x, p.rows, p.ws);
        };
        match next {
            Some(next) => {
                let [a, b] = blocks;
                self.pool.run_each(&mut [next, a, b], &run);
            }
            None => self.pool.run_each(&mut { blocks }, &run),
        }
        let w = 2 * self.act_dim;
        for r in &self.actor_rows {
            let out = net.output(r.rows, &r.ws);
            self.pi_out[r.start * w..(r.start + r.rows) * w].copy_from_slice(out);
        }
    }

    /// Twin-Q critics: the target `y = r + gamma (1 - terminated) (min Q'(s', a') - alpha log
    /// pi(a'|s'))`, one regression each, then (when the actor steps) `Q(s, a~)` with the updated
    /// critics and the actor loss's input gradient through each.
    fn fit_twin_q(&mut self, batch: &Batch, plan: Plan, stats: &mut UpdateStats) {
        let b = plan.b;
        let s2a2 = &self.s2a2;
        self.pool.run_each(&mut self.critics, &|_, c| {
            c.q_next.copy_from_slice(c.unit.forward_target(s2a2, b));
        });
        self.clock.mark(Phase::TargetForward);
        let [c0, c1] = &self.critics;
        soft_value(
            &c0.q_next,
            &c1.q_next,
            &self.sample_next.log_prob[..b],
            plan.alpha,
            &mut self.v_target,
        );
        bellman_target(
            &batch.reward,
            &batch.terminated,
            &self.v_target,
            self.config.reward_scale as f32,
            self.config.gamma as f32,
            &mut self.y,
        );
        self.clock.mark(Phase::Targets);
        let (sa, s_pi, y) = (&self.sa, &self.s_pi, &self.y);
        self.pool.run_each(&mut self.critics, &|_, c| {
            c.regress(sa, y, b, 1.0);
            if plan.actor {
                c.q_at_policy(s_pi, b);
            }
        });
        self.clock.mark(Phase::CriticFit);
        if plan.actor {
            stats.actor_loss = self.actor_loss(plan);
            self.clock.mark(Phase::ActorLoss);
            let (s_pi, d_q) = (&self.s_pi, &self.d_q);
            self.pool.run_each(&mut self.critics, &|k, c| {
                c.policy_input_gradient(s_pi, b, &d_q[k]);
            });
            self.clock.mark(Phase::CriticInputGradient);
        }
    }

    /// The value variant: from the current parameters, `Q(s, a~)`, `V(s)` and `V_target(s')`;
    /// the Q target `reward_scale r + gamma (1 - terminated) V_target(s')` and the V target
    /// `min Q(s, a~) - alpha log pi(a~|s)`; then per critic the actor loss's input gradient
    /// (when the actor steps) and the regression, and the value network's regression.
    fn fit_with_value(&mut self, batch: &Batch, plan: Plan, stats: &mut UpdateStats) {
        let b = plan.b;
        let value = self
            .value
            .as_mut()
            .expect("value variant has a value network");
        {
            let [c0, c1] = &mut self.critics;
            let mut parts = [Part::Critic(c0), Part::Critic(c1), Part::Value(value)];
            let s_pi = &self.s_pi;
            self.pool.run_each(&mut parts, &|_, part| match part {
                Part::Critic(c) => c.q_at_policy(s_pi, b),
                Part::Value(v) => {
                    v.v.copy_from_slice(v.unit.forward(&batch.obs, b));
                    v.v_next
                        .copy_from_slice(v.unit.forward_target(&batch.next_obs, b));
                }
            });
        }
        self.clock.mark(Phase::TargetForward);
        bellman_target(
            &batch.reward,
            &batch.terminated,
            &value.v_next,
            self.config.reward_scale as f32,
            self.config.gamma as f32,
            &mut self.y,
        );
        let [c0, c1] = &self.critics;
        soft_value(
            &c0.q_pi,
            &c1.q_pi,
            &self.sample_pi.log_prob[..b],
            plan.alpha,
            &mut self.v_target,
        );
        self.clock.mark(Phase::Targets);
        if plan.actor {
            stats.actor_loss = self.actor_loss(plan);
            self.clock.mark(Phase::ActorLoss);
        }
        let value = self.value.as_mut().expect("value network");
        let [c0, c1] = &mut self.critics;
        let mut parts = [Part::Critic(c0), Part::Critic(c1), Part::Value(value)];
        let (sa, s_pi, y, d_q, vt) = (&self.sa, &self.s_pi, &self.y, &self.d_q, &self.v_target);
        self.pool.run_each(&mut parts, &|k, part| match part {
            Part::Critic(c) => {
                if plan.actor {
                    c.policy_input_gradient(s_pi, b, &d_q[k]);
                }
                // 0.5 * MSE, as in the paper.
                c.regress(sa, y, b, 0.5);
            }
            Part::Value(v) => {
                v.loss = mse(&v.v, vt, 0.5, &mut v.dv);
                v.unit.backward(&batch.obs, b, &v.dv, None);
                v.unit.step();
            }
        });
        // The critics' input gradients run inside these tasks: counted as fit.
        self.clock.mark(Phase::CriticFit);
        let v = self.value.as_ref().expect("value network");
        stats.value_loss = v.loss;
        if !v.unit.finite {
            stats.non_finite = Some("vf");
        }
    }

    /// The actor loss `mean(alpha log pi(a~|s) - min Q(s, a~))` from each critic's `q_pi` and
    /// the policy sample's `log_prob`; its gradients go into `d_q` and `d_log_prob`.
    fn actor_loss(&mut self, plan: Plan) -> f32 {
        let [c0, c1] = &self.critics;
        let [d0, d1] = &mut self.d_q;
        actor_loss(
            &c0.q_pi,
            &c1.q_pi,
            &self.sample_pi.log_prob[..plan.b],
            plan.alpha,
            d0,
            d1,
            &mut self.d_log_prob,
        )
    }

    /// Moves the targets toward their networks: the critics' in the twin-Q variant, the value
    /// network's in the value variant.
    fn move_targets(&mut self) {
        let tau = self.config.tau as f32;
        match &mut self.value {
            None => self
                .pool
                .run_each(&mut self.critics, &|_, c| c.unit.polyak(tau)),
            Some(v) => v.unit.polyak(tau),
        }
    }

    /// Test hook: the actor loss `mean(alpha log pi(a~|s) - min Q(s, a~))` on `obs` with the
    /// noise `eps` (`batch_size x act_dim`) against the current critics, and its gradient with
    /// respect to every actor parameter, computed by the code the update uses. Nothing is
    /// stepped.
    #[doc(hidden)]
    pub fn actor_loss_and_gradient(&mut self, obs: &[f32], eps: &[f32]) -> (f32, Vec<f32>) {
        let b = self.config.batch_size;
        let (od, ad) = (self.obs_dim, self.act_dim);
        let plan = Plan {
            b,
            alpha: self.alpha(),
            actor: true,
            target: false,
        };
        let bounds = self.bounds();
        self.actor_forward(obs, None, b);
        self.sample_pi.sample(&self.pi_out, eps, b, bounds);
        concat_rows(obs, od, &self.sample_pi.action, ad, &mut self.s_pi);
        for c in &mut self.critics {
            c.q_at_policy(&self.s_pi, b);
        }
        let loss = self.actor_loss(plan);
        let (s_pi, d_q) = (&self.s_pi, &self.d_q);
        self.pool.run_each(&mut self.critics, &|k, c| {
            c.policy_input_gradient(s_pi, b, &d_q[k]);
        });
        self.actor_gradient(obs, b);
        (loss, self.actor.grads.clone())
    }

    /// FNV-1a of the bits of every parameter of every network, in [`Agent::networks`] order:
    /// equal digests mean bit-identical weights.
    pub fn parameter_digest(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for net in self.network_refs() {
            for p in &net.params {
                for b in p.to_bits().to_le_bytes() {
                    h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
                }
            }
        }
        h
    }

    /// Test hook: the actor's parameters, writable.
    #[doc(hidden)]
    pub fn actor_params_mut(&mut self) -> &mut [f32] {
        &mut self.actor.net.params
    }

    /// The critics' summed loss and mean Q value on the minibatch.
    fn critic_stats(&self, b: usize, stats: &mut UpdateStats) {
        let [c0, c1] = &self.critics;
        stats.critic_loss = c0.loss + c1.loss;
        stats.q_mean = (c0.q.iter().chain(&c1.q).sum::<f32>()) / (2 * b) as f32;
        if !c0.unit.finite {
            stats.non_finite = Some("qf1");
        } else if !c1.unit.finite {
            stats.non_finite = Some("qf2");
        }
    }

    /// Entropy estimate, and one Adam step of `log_alpha` toward the entropy target when the
    /// temperature is learned.
    fn temperature_step(&mut self, b: usize, stats: &mut UpdateStats) {
        let log_prob = &self.sample_pi.log_prob[..b];
        stats.entropy = -log_prob.iter().sum::<f32>() / b as f32;
        if self.config.autotune {
            let (loss, grad) = alpha_loss(
                self.log_alpha,
                log_prob,
                self.config.target_entropy.resolve(self.act_dim) as f32,
            );
            stats.alpha_loss = loss;
            let mut p = [self.log_alpha];
            if !self.alpha_adam.step(&mut p, &[grad]) && stats.non_finite.is_none() {
                stats.non_finite = Some("log_alpha");
            }
            self.log_alpha = p[0];
        }
    }

    /// [`Agent::actor_gradient`], then one Adam step; notes a non-finite actor parameter.
    fn actor_step(&mut self, obs: &[f32], b: usize, stats: &mut UpdateStats) {
        self.actor_gradient(obs, b);
        self.clock.mark(Phase::ActorBackward);
        if !self.actor.step() && stats.non_finite.is_none() {
            stats.non_finite = Some("actor");
        }
    }

    /// Given each critic's input gradient of the actor loss: sums their action columns and goes
    /// back through the tanh-Gaussian head and the actor into the actor's gradient.
    fn actor_gradient(&mut self, obs: &[f32], b: usize) {
        let (od, ad) = (self.obs_dim, self.act_dim);
        let [c0, c1] = &self.critics;
        for ((d, a), b) in self.d_action[..b * ad]
            .iter_mut()
            .zip(&c0.d_action)
            .zip(&c1.d_action)
        {
            *d = a + b;
        }
        self.sample_pi
            .backward(&self.d_action, &self.d_log_prob, b, &mut self.d_out);
        // Each row block's gradient on its own task, then their sum in a fixed order.
        let (net, d_out) = (&self.actor.net, &self.d_out);
        self.pool.run_each(&mut self.actor_rows, &|_, r| {
            let (x, dout) = (r.of(obs, od), r.of(d_out, 2 * ad));
            net.backward(x, r.rows, &mut r.ws, dout, Some(&mut r.grads), None);
        });
        let [r0, r1] = &self.actor_rows;
        for (g, (a, b)) in self
            .actor
            .grads
            .iter_mut()
            .zip(r0.grads.iter().zip(&r1.grads))
        {
            *g = a + b;
        }
    }

    /// Every network in a fixed order: actor, qf1, qf2, qf1_target, qf2_target, then vf and
    /// vf_target in the value variant.
    fn network_refs(&self) -> Vec<&Mlp> {
        let [c0, c1] = &self.critics;
        let mut out = vec![&self.actor.net, &c0.unit.net, &c1.unit.net];
        out.extend(c0.unit.target.as_ref());
        out.extend(c1.unit.target.as_ref());
        if let Some(v) = &self.value {
            out.extend(v.unit.networks());
        }
        out
    }

    /// Every network, in a fixed order: actor, qf1, qf2, qf1_target, qf2_target, then vf and
    /// vf_target in the value variant.
    pub fn networks(&self) -> Vec<Mlp> {
        self.network_refs().into_iter().cloned().collect()
    }

    /// The name of the first network with a non-finite parameter, if any.
    pub fn first_non_finite_network(&self) -> Option<String> {
        std::iter::once(&self.actor)
            .chain(self.critics.iter().map(|c| &c.unit))
            .chain(self.value.iter().map(|v| &v.unit))
            .find_map(|u| u.first_non_finite())
            .map(str::to_string)
    }

    /// Adds every network, target and optimizer state to a checkpoint's tensors (and the
    /// temperature), and returns the counters `state.json` keeps.
    pub(crate) fn save(&self, out: &mut TensorsOut) -> AgentCounters {
        self.actor.save(out);
        for c in &self.critics {
            c.unit.save(out);
        }
        if let Some(v) = &self.value {
            v.unit.save(out);
        }
        out.scalar("log_alpha", self.log_alpha);
        AgentCounters {
            updates: self.updates,
            log_alpha: self.log_alpha,
            alpha_adam: [self.alpha_adam.m[0], self.alpha_adam.v[0]],
            alpha_adam_steps: self.alpha_adam.t,
            rng: self.rng.clone(),
        }
    }

    /// Reads back what [`Agent::save`] wrote.
    pub(crate) fn load(
        &mut self,
        input: &TensorsIn,
        counters: &AgentCounters,
    ) -> Result<(), SacError> {
        self.actor.load(input)?;
        for c in &mut self.critics {
            c.unit.load(input)?;
        }
        if let Some(v) = &mut self.value {
            v.unit.load(input)?;
        }
        self.log_alpha = input.scalar("log_alpha")?;
        self.alpha_adam.m[0] = counters.alpha_adam[0];
        self.alpha_adam.v[0] = counters.alpha_adam[1];
        self.alpha_adam.t = counters.alpha_adam_steps;
        self.updates = counters.updates;
        self.rng = counters.rng.clone();
        Ok(())
    }
}
