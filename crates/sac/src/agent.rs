//! The SAC learner: networks, optimizers and the update of both variants.

use std::sync::{Arc, Mutex};

use sacsim_envs::WorkerPool;

use crate::losses::{actor_loss, alpha_loss, bellman_target, mse, soft_value};
use crate::policy::{LogStdBounds, PolicySample, deterministic_action, fill_normal};
use crate::{Adam, AdamConfig, Batch, Mlp, MlpWorkspace, SacConfig, SimRng, Variant};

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

/// One Q network with its target, optimizer and buffers; each critic is updated on its own task.
#[derive(Debug)]
pub(crate) struct Critic {
    pub net: Mlp,
    pub target: Mlp,
    pub adam: Adam,
    grads: Vec<f32>,
    ws: MlpWorkspace,
    ws_target: MlpWorkspace,
    /// Q(s, a) on the minibatch.
    q: Vec<f32>,
    /// Q(s, a~) for the actor loss.
    q_pi: Vec<f32>,
    /// Target Q(s', a').
    q_next: Vec<f32>,
    dq: Vec<f32>,
    /// Input gradient of the actor pass.
    dx: Vec<f32>,
    loss: f32,
    /// Whether the last Adam step left every parameter finite.
    finite: bool,
}

impl Critic {
    fn new(name: &str, sizes: &[usize], batch: usize, adam: AdamConfig, rng: &mut SimRng) -> Self {
        let net = Mlp::new(name, sizes, rng);
        let mut target = net.clone();
        target.rename(&format!("{name}_target"));
        Critic {
            adam: Adam::new(adam, net.params.len()),
            grads: vec![0.0; net.params.len()],
            ws: net.workspace(batch),
            ws_target: net.workspace(batch),
            q: vec![0.0; batch],
            q_pi: vec![0.0; batch],
            q_next: vec![0.0; batch],
            dq: vec![0.0; batch],
            dx: vec![0.0; batch * sizes[0]],
            loss: 0.0,
            finite: true,
            net,
            target,
        }
    }

    /// Forward on `x`, regress toward `y` with a mean squared error (times `weight`), step Adam.
    fn regress(&mut self, x: &[f32], y: &[f32], batch: usize, weight: f32) {
        let out = self.net.forward(x, batch, &mut self.ws);
        self.q.copy_from_slice(out);
        self.loss = mse(&self.q, y, weight, &mut self.dq);
        self.net.backward(
            x,
            batch,
            &mut self.ws,
            &self.dq,
            Some(&mut self.grads),
            None,
        );
        self.finite = self.adam.step(&mut self.net.params, &self.grads);
    }
}

/// The state-value network of the value variant.
#[derive(Debug)]
pub(crate) struct ValueNet {
    pub net: Mlp,
    pub target: Mlp,
    pub adam: Adam,
    grads: Vec<f32>,
    ws: MlpWorkspace,
    ws_target: MlpWorkspace,
    v: Vec<f32>,
    v_next: Vec<f32>,
    dv: Vec<f32>,
    loss: f32,
    finite: bool,
}

/// The SAC learner: actor, twin critics (and the value network of the value variant),
/// temperature, their optimizers, and preallocated buffers for one minibatch size.
///
/// Critic work runs as two tasks on a [`WorkerPool`] (one per critic, plus the value network's
/// in the value variant); the split is fixed, so the result is the same for any thread count.
pub struct Agent {
    config: SacConfig,
    obs_dim: usize,
    act_dim: usize,
    pub(crate) actor: Mlp,
    pub(crate) actor_adam: Adam,
    actor_grads: Vec<f32>,
    /// Actor workspaces: [next_obs pass, obs pass].
    actor_ws: [MlpWorkspace; 2],
    pub(crate) critics: [Mutex<Critic>; 2],
    pub(crate) value: Option<Mutex<ValueNet>>,
    pub(crate) log_alpha: f32,
    pub(crate) alpha_adam: Adam,
    pub(crate) rng: SimRng,
    pool: Arc<WorkerPool>,
    pub(crate) updates: u64,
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

/// The actor loss `mean(alpha log pi(a~|s) - min Q(s, a~))` from each critic's `q_pi` and the
/// policy sample's `log_prob`; writes its gradients into `d_q` and `d_log_prob`.
fn actor_loss_at_s_pi(
    critics: &[Mutex<Critic>; 2],
    log_prob: &[f32],
    alpha: f32,
    d_q: &mut [Vec<f32>; 2],
    d_log_prob: &mut [f32],
) -> f32 {
    let c0 = critics[0].lock().expect("lock");
    let c1 = critics[1].lock().expect("lock");
    let [d0, d1] = d_q;
    actor_loss(&c0.q_pi, &c1.q_pi, log_prob, alpha, d0, d1, d_log_prob)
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
        let actor = Mlp::new("actor", &sizes(obs_dim, 2 * act_dim), &mut rng);
        let critic_sizes = sizes(obs_dim + act_dim, 1);
        let critics = [
            Mutex::new(Critic::new(
                "qf1",
                &critic_sizes,
                b,
                adam(config.critic_lr),
                &mut rng,
            )),
            Mutex::new(Critic::new(
                "qf2",
                &critic_sizes,
                b,
                adam(config.critic_lr),
                &mut rng,
            )),
        ];
        let value = (config.variant == Variant::SacV).then(|| {
            let net = Mlp::new("vf", &sizes(obs_dim, 1), &mut rng);
            let mut target = net.clone();
            target.rename("vf_target");
            Mutex::new(ValueNet {
                adam: Adam::new(adam(config.critic_lr), net.params.len()),
                grads: vec![0.0; net.params.len()],
                ws: net.workspace(b),
                ws_target: net.workspace(b),
                v: vec![0.0; b],
                v_next: vec![0.0; b],
                dv: vec![0.0; b],
                loss: 0.0,
                finite: true,
                net,
                target,
            })
        });
        Agent {
            obs_dim,
            act_dim,
            actor_adam: Adam::new(adam(config.actor_lr), actor.params.len()),
            actor_grads: vec![0.0; actor.params.len()],
            actor_ws: [actor.workspace(b), actor.workspace(b)],
            act_ws: actor.workspace(1),
            act_obs: vec![0.0; obs_dim],
            act_sample: PolicySample::new(act_dim, 1),
            act_eps: vec![0.0; act_dim],
            actor,
            critics,
            value,
            log_alpha: (config.alpha as f32).ln(),
            alpha_adam: Adam::new(adam(config.alpha_lr), 1),
            rng,
            pool,
            updates: 0,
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
        &self.actor
    }

    fn bounds(&self) -> LogStdBounds {
        LogStdBounds {
            min: self.config.log_std_min as f32,
            max: self.config.log_std_max as f32,
        }
    }

    fn ensure_act_capacity(&mut self, rows: usize) {
        if self.act_obs.len() < rows * self.obs_dim {
            self.act_ws = self.actor.workspace(rows);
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
        let out = self
            .actor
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

    /// One gradient update on `batch`, in order: target, critic, actor, temperature, Polyak.
    pub fn update(&mut self, batch: &Batch) -> UpdateStats {
        match self.config.variant {
            Variant::Sac => self.update_sac(batch),
            Variant::SacV => self.update_sac_v(batch),
        }
    }

    fn update_sac(&mut self, batch: &Batch) -> UpdateStats {
        let b = batch.size;
        let (od, ad) = (self.obs_dim, self.act_dim);
        let alpha = self.alpha();
        let gamma = self.config.gamma as f32;
        let bounds = self.bounds();
        let update_actor = self
            .updates
            .is_multiple_of(self.config.actor_update_interval);
        let update_target = self
            .updates
            .is_multiple_of(self.config.target_update_interval);

        // Actor forward on s' (for the target) and on s (for the actor loss), one task each:
        // the actor's parameters do not change before the actor step.
        fill_normal(&mut self.rng, &mut self.eps[..2 * b * ad]);
        {
            let actor = &self.actor;
            let [w0, w1] = &mut self.actor_ws;
            let ws = [Mutex::new(w0), Mutex::new(w1)];
            let inputs = [&batch.next_obs[..], &batch.obs[..]];
            self.pool.run(2, &|k| {
                let mut w = ws[k].lock().expect("task lock");
                actor.forward(inputs[k], b, &mut w);
            });
        }
        let (eps_next, eps_pi) = self.eps[..2 * b * ad].split_at(b * ad);
        self.sample_next
            .sample(self.actor.output(b, &self.actor_ws[0]), eps_next, b, bounds);
        self.sample_pi
            .sample(self.actor.output(b, &self.actor_ws[1]), eps_pi, b, bounds);
        concat_rows(
            &batch.next_obs,
            od,
            &self.sample_next.action,
            ad,
            &mut self.s2a2,
        );
        concat_rows(&batch.obs, od, &batch.action, ad, &mut self.sa);
        concat_rows(&batch.obs, od, &self.sample_pi.action, ad, &mut self.s_pi);

        // 1. Target: y = r + gamma (1 - terminated) (min Q'(s', a') - alpha log pi(a'|s')).
        {
            let critics = &self.critics;
            let s2a2 = &self.s2a2;
            self.pool.run(2, &|k| {
                let mut c = critics[k].lock().expect("task lock");
                let c = &mut *c;
                let out = c.target.forward(s2a2, b, &mut c.ws_target);
                c.q_next.copy_from_slice(out);
            });
        }
        {
            let c0 = self.critics[0].lock().expect("lock");
            let c1 = self.critics[1].lock().expect("lock");
            soft_value(
                &c0.q_next,
                &c1.q_next,
                &self.sample_next.log_prob[..b],
                alpha,
                &mut self.v_target,
            );
            bellman_target(
                &batch.reward,
                &batch.terminated,
                &self.v_target,
                self.config.reward_scale as f32,
                gamma,
                &mut self.y,
            );
        }

        // 2. Critics: regress Q(s, a) on y; then, with the updated critic, Q(s, a~) for the actor.
        {
            let critics = &self.critics;
            let (sa, s_pi, y) = (&self.sa, &self.s_pi, &self.y);
            self.pool.run(2, &|k| {
                let mut c = critics[k].lock().expect("task lock");
                c.regress(sa, y, b, 1.0);
                if update_actor {
                    let c = &mut *c;
                    let out = c.net.forward(s_pi, b, &mut c.ws);
                    c.q_pi.copy_from_slice(out);
                }
            });
        }
        let mut stats = UpdateStats::default();
        self.critic_stats(b, &mut stats);

        // 3. Actor: mean(alpha log pi(a~|s) - min Q(s, a~)), through both critics to the action.
        if update_actor {
            stats.actor_loss = actor_loss_at_s_pi(
                &self.critics,
                &self.sample_pi.log_prob[..b],
                alpha,
                &mut self.d_q,
                &mut self.d_log_prob,
            );
            if !self.actor_backward(&batch.obs, b) && stats.non_finite.is_none() {
                stats.non_finite = Some("actor");
            }
            // 4. Temperature toward the entropy target.
            self.temperature_step(b, &mut stats);
        }
        stats.actor_updated = update_actor;

        // 5. Polyak averaging of the target critics.
        if update_target {
            let tau = self.config.tau as f32;
            let critics = &self.critics;
            self.pool.run(2, &|k| {
                let mut c = critics[k].lock().expect("task lock");
                let c = &mut *c;
                c.target.polyak_from(&c.net, tau);
            });
        }
        self.updates += 1;
        stats.alpha = self.alpha();
        stats
    }

    /// Backward of the actor loss through each critic to its action input (one task each), then
    /// the actor step; `false` if it left a non-finite actor parameter.
    fn actor_backward(&mut self, obs: &[f32], b: usize) -> bool {
        self.critic_input_gradients(b);
        self.actor_step(obs, b)
    }

    /// Each critic's input gradient of the actor loss (`d_q`) at `s_pi`, one task each. Critic
    /// parameters and their gradients are not touched.
    fn critic_input_gradients(&mut self, b: usize) {
        let critics = &self.critics;
        let (s_pi, d_q) = (&self.s_pi, &self.d_q);
        self.pool.run(2, &|k| {
            let mut c = critics[k].lock().expect("task lock");
            let c = &mut *c;
            c.net
                .backward(s_pi, b, &mut c.ws, &d_q[k][..b], None, Some(&mut c.dx));
        });
    }

    /// Test hook: the actor loss `mean(alpha log pi(a~|s) - min Q(s, a~))` on `obs` with the
    /// noise `eps` (`batch_size x act_dim`) against the current critics, and its gradient with
    /// respect to every actor parameter, computed by the code the update uses. Nothing is
    /// stepped.
    #[doc(hidden)]
    pub fn actor_loss_and_gradient(&mut self, obs: &[f32], eps: &[f32]) -> (f32, Vec<f32>) {
        let b = self.config.batch_size;
        let (od, ad) = (self.obs_dim, self.act_dim);
        let (alpha, bounds) = (self.alpha(), self.bounds());
        self.actor.forward(obs, b, &mut self.actor_ws[1]);
        self.sample_pi
            .sample(self.actor.output(b, &self.actor_ws[1]), eps, b, bounds);
        concat_rows(obs, od, &self.sample_pi.action, ad, &mut self.s_pi);
        for c in &self.critics {
            let mut c = c.lock().expect("lock");
            let c = &mut *c;
            let out = c.net.forward(&self.s_pi, b, &mut c.ws);
            c.q_pi.copy_from_slice(out);
        }
        let loss = actor_loss_at_s_pi(
            &self.critics,
            &self.sample_pi.log_prob[..b],
            alpha,
            &mut self.d_q,
            &mut self.d_log_prob,
        );
        self.critic_input_gradients(b);
        self.actor_gradient(obs, b);
        (loss, self.actor_grads.clone())
    }

    /// FNV-1a of the bits of every parameter of every network, in [`Agent::networks`] order:
    /// equal digests mean bit-identical weights.
    pub fn parameter_digest(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for net in self.networks() {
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
        &mut self.actor.params
    }

    /// The critics' summed loss and mean Q value on the minibatch.
    fn critic_stats(&self, b: usize, stats: &mut UpdateStats) {
        let c0 = self.critics[0].lock().expect("lock");
        let c1 = self.critics[1].lock().expect("lock");
        stats.critic_loss = c0.loss + c1.loss;
        stats.q_mean = (c0.q.iter().chain(&c1.q).sum::<f32>()) / (2 * b) as f32;
        if !c0.finite {
            stats.non_finite = Some("qf1");
        } else if !c1.finite {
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

    /// [`Agent::actor_gradient`], then one Adam step. Returns whether the actor's parameters
    /// are all finite after it.
    fn actor_step(&mut self, obs: &[f32], b: usize) -> bool {
        self.actor_gradient(obs, b);
        self.actor_adam
            .step(&mut self.actor.params, &self.actor_grads)
    }

    /// Given each critic's input gradient of the actor loss: sums their action columns and goes
    /// back through the tanh-Gaussian head and the actor into `actor_grads`.
    fn actor_gradient(&mut self, obs: &[f32], b: usize) {
        let (od, ad) = (self.obs_dim, self.act_dim);
        {
            let c0 = self.critics[0].lock().expect("lock");
            let c1 = self.critics[1].lock().expect("lock");
            let w = od + ad;
            for i in 0..b {
                for j in 0..ad {
                    self.d_action[i * ad + j] = c0.dx[i * w + od + j] + c1.dx[i * w + od + j];
                }
            }
        }
        self.sample_pi
            .backward(&self.d_action, &self.d_log_prob, b, &mut self.d_out);
        self.actor.backward(
            obs,
            b,
            &mut self.actor_ws[1],
            &self.d_out[..b * 2 * ad],
            Some(&mut self.actor_grads),
            None,
        );
    }

    fn update_sac_v(&mut self, batch: &Batch) -> UpdateStats {
        let b = batch.size;
        let (od, ad) = (self.obs_dim, self.act_dim);
        let alpha = self.alpha();
        let gamma = self.config.gamma as f32;
        let bounds = self.bounds();
        let scale = self.config.reward_scale as f32;
        let update_actor = self
            .updates
            .is_multiple_of(self.config.actor_update_interval);
        let value = self
            .value
            .as_ref()
            .expect("value variant has a value network");

        // Actor forward on s and a sample a~ ~ pi(.|s).
        fill_normal(&mut self.rng, &mut self.eps[..b * ad]);
        self.actor.forward(&batch.obs, b, &mut self.actor_ws[1]);
        self.sample_pi.sample(
            self.actor.output(b, &self.actor_ws[1]),
            &self.eps[..b * ad],
            b,
            bounds,
        );
        concat_rows(&batch.obs, od, &batch.action, ad, &mut self.sa);
        concat_rows(&batch.obs, od, &self.sample_pi.action, ad, &mut self.s_pi);

        // 1. Targets, from the current parameters: Q(s, a~) per critic, V(s), V_target(s').
        {
            let critics = &self.critics;
            let s_pi = &self.s_pi;
            self.pool.run(3, &|k| {
                if k < 2 {
                    let mut c = critics[k].lock().expect("task lock");
                    let c = &mut *c;
                    let out = c.net.forward(s_pi, b, &mut c.ws);
                    c.q_pi.copy_from_slice(out);
                } else {
                    let mut v = value.lock().expect("task lock");
                    let v = &mut *v;
                    let out = v.net.forward(&batch.obs, b, &mut v.ws);
                    v.v.copy_from_slice(out);
                    let out = v.target.forward(&batch.next_obs, b, &mut v.ws_target);
                    v.v_next.copy_from_slice(out);
                }
            });
        }
        let mut stats = UpdateStats::default();
        {
            let c0 = self.critics[0].lock().expect("lock");
            let c1 = self.critics[1].lock().expect("lock");
            let v = value.lock().expect("lock");
            // Q target: reward_scale r + gamma (1 - terminated) V_target(s').
            bellman_target(
                &batch.reward,
                &batch.terminated,
                &v.v_next,
                scale,
                gamma,
                &mut self.y,
            );
            // V target: min Q(s, a~) - alpha log pi(a~|s).
            soft_value(
                &c0.q_pi,
                &c1.q_pi,
                &self.sample_pi.log_prob[..b],
                alpha,
                &mut self.v_target,
            );
        }
        stats.actor_loss = actor_loss_at_s_pi(
            &self.critics,
            &self.sample_pi.log_prob[..b],
            alpha,
            &mut self.d_q,
            &mut self.d_log_prob,
        );
        // 2. Critics and value network: actor-pass input gradients first (they need the
        // forward on s_pi), then each regression and Adam step.
        {
            let critics = &self.critics;
            let (sa, s_pi, y, d_q, vt) = (&self.sa, &self.s_pi, &self.y, &self.d_q, &self.v_target);
            self.pool.run(3, &|k| {
                if k < 2 {
                    let mut c = critics[k].lock().expect("task lock");
                    let c = &mut *c;
                    if update_actor {
                        c.net
                            .backward(s_pi, b, &mut c.ws, &d_q[k][..b], None, Some(&mut c.dx));
                    }
                    // 0.5 * MSE, as in the paper.
                    c.regress(sa, y, b, 0.5);
                } else {
                    let mut v = value.lock().expect("task lock");
                    let v = &mut *v;
                    v.loss = mse(&v.v, vt, 0.5, &mut v.dv);
                    v.net
                        .backward(&batch.obs, b, &mut v.ws, &v.dv, Some(&mut v.grads), None);
                    v.finite = v.adam.step(&mut v.net.params, &v.grads);
                }
            });
        }
        self.critic_stats(b, &mut stats);
        {
            let v = value.lock().expect("lock");
            stats.value_loss = v.loss;
            if !v.finite && stats.non_finite.is_none() {
                stats.non_finite = Some("vf");
            }
        }
        if update_actor {
            // 3. Actor.
            if !self.actor_step(&batch.obs, b) && stats.non_finite.is_none() {
                stats.non_finite = Some("actor");
            }
            // 4. Temperature (fixed unless autotune is on).
            self.temperature_step(b, &mut stats);
        } else {
            stats.actor_loss = 0.0;
        }
        stats.actor_updated = update_actor;
        // 5. Polyak averaging of the target value network.
        if self
            .updates
            .is_multiple_of(self.config.target_update_interval)
        {
            let value = self.value.as_ref().expect("value variant");
            let mut v = value.lock().expect("lock");
            let v = &mut *v;
            v.target.polyak_from(&v.net, self.config.tau as f32);
        }
        self.updates += 1;
        stats.alpha = self.alpha();
        stats
    }

    /// Every network, in a fixed order: actor, qf1, qf2, qf1_target, qf2_target, then vf and
    /// vf_target in the value variant.
    pub fn networks(&self) -> Vec<Mlp> {
        let mut out = vec![self.actor.clone()];
        let c: Vec<_> = self
            .critics
            .iter()
            .map(|c| c.lock().expect("lock"))
            .collect();
        out.push(c[0].net.clone());
        out.push(c[1].net.clone());
        out.push(c[0].target.clone());
        out.push(c[1].target.clone());
        if let Some(v) = &self.value {
            let v = v.lock().expect("lock");
            out.push(v.net.clone());
            out.push(v.target.clone());
        }
        out
    }

    /// The name of the first network with a non-finite parameter, if any.
    pub fn first_non_finite_network(&self) -> Option<String> {
        let bad = |n: &Mlp| (!n.is_finite()).then(|| n.name().to_string());
        if let Some(name) = bad(&self.actor) {
            return Some(name);
        }
        for c in &self.critics {
            let c = c.lock().expect("lock");
            if let Some(name) = bad(&c.net).or_else(|| bad(&c.target)) {
                return Some(name);
            }
        }
        let v = self.value.as_ref()?.lock().expect("lock");
        bad(&v.net).or_else(|| bad(&v.target))
    }
}
