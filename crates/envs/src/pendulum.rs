//! Gymnasium's Pendulum-v1, reproduced exactly.

use crate::rng::{SimRng, rng_from_seed, uniform};
use crate::{BoxSpace, Env, EnvError, EnvSnapshot, StepInfo, validate_action};

/// Gravity (m/s^2). Gymnasium's default for Pendulum-v1 is 10.0, not 9.81.
pub const PENDULUM_G: f64 = 10.0;
/// Bob mass (kg).
pub const PENDULUM_MASS: f64 = 1.0;
/// Rod length (m).
pub const PENDULUM_LENGTH: f64 = 1.0;
/// Timestep (s).
pub const PENDULUM_DT: f64 = 0.05;
/// Angular speed limit (rad/s).
pub const PENDULUM_MAX_SPEED: f64 = 8.0;
/// Torque limit (N m).
pub const PENDULUM_MAX_TORQUE: f64 = 2.0;
/// Episode length: truncated after this many steps.
pub const PENDULUM_MAX_EPISODE_STEPS: usize = 200;
/// Reset draws the angle from `U(-PENDULUM_RESET_ANGLE, PENDULUM_RESET_ANGLE)`.
pub const PENDULUM_RESET_ANGLE: f64 = std::f64::consts::PI;
/// Reset draws the angular speed from `U(-PENDULUM_RESET_SPEED, PENDULUM_RESET_SPEED)`.
pub const PENDULUM_RESET_SPEED: f64 = 1.0;
/// Weight of the squared angular speed in the cost.
pub const PENDULUM_SPEED_COST: f64 = 0.1;
/// Mean evaluation return at which sacsim counts the swing-up as solved (Gymnasium registers
/// none; -200 is the usual bar, e.g. rl-baselines3-zoo's benchmark).
pub const PENDULUM_REWARD_THRESHOLD: f64 = -200.0;
/// Weight of the squared torque in the cost.
pub const PENDULUM_TORQUE_COST: f64 = 0.001;

/// The inverted pendulum swing-up, exactly Gymnasium's `Pendulum-v1`.
///
/// **Description.** A rod hinged at one end starts at a random angle and must be swung up and
/// balanced upright (`theta = 0`) with a limited torque.
///
/// **Action space.** 1-d torque in `[-2, 2]` ([`PENDULUM_MAX_TORQUE`]); the step clips it.
///
/// **Observation.**
///
/// | index | value | min | max |
/// |---|---|---|---|
/// | 0 | `cos(theta)` | -1 | 1 |
/// | 1 | `sin(theta)` | -1 | 1 |
/// | 2 | `theta_dot` | -8 | 8 |
///
/// Values are rounded to `f32`, as the reference returns them.
///
/// **Reward.** `-(angle_normalize(theta)^2 + 0.1 theta_dot^2 + 0.001 u^2)` from the state before
/// the step, one term `cost` (negated).
///
/// **Start state.** `theta ~ U(-pi, pi)`, `theta_dot ~ U(-1, 1)`.
///
/// **Episode end.** Never terminates; truncated after 200 steps by the [`crate::TimeLimit`] the
/// factory applies.
///
/// **Reference.** Gymnasium 1.4.0 `Pendulum-v1` with `g = 10`: same dynamics (semi-implicit
/// Euler, speed clipped before the angle update), same `f32` arithmetic where the reference has
/// it (the torque), matched to 1e-6 on recorded trajectories. It differs only in its random
/// stream: resets draw from the same distributions with sacsim's generator.
#[derive(Debug, Clone)]
pub struct Pendulum {
    theta: f64,
    theta_dot: f64,
    rng: SimRng,
    observation_space: BoxSpace,
    action_space: BoxSpace,
}

impl Default for Pendulum {
    fn default() -> Self {
        Self::new()
    }
}

/// `((x + pi) mod 2 pi) - pi` with a floored modulo, in `[-pi, pi)`.
pub fn angle_normalize(x: f64) -> f64 {
    use std::f64::consts::PI;
    (x + PI).rem_euclid(2.0 * PI) - PI
}

impl Pendulum {
    /// A pendulum hanging at rest, seeded with 0 until the first `reset`.
    pub fn new() -> Self {
        Pendulum {
            theta: 0.0,
            theta_dot: 0.0,
            rng: rng_from_seed(0),
            observation_space: BoxSpace::new(
                vec![-1.0, -1.0, -PENDULUM_MAX_SPEED],
                vec![1.0, 1.0, PENDULUM_MAX_SPEED],
            ),
            action_space: BoxSpace::uniform(1, -PENDULUM_MAX_TORQUE, PENDULUM_MAX_TORQUE),
        }
    }

    /// The state `(theta, theta_dot)`.
    pub fn state(&self) -> [f64; 2] {
        [self.theta, self.theta_dot]
    }

    /// Sets the state directly (e.g. to replay a recorded trajectory).
    pub fn set_state(&mut self, state: [f64; 2]) -> Result<(), EnvError> {
        if !state.iter().all(|v| v.is_finite()) {
            return Err(EnvError::BadState(format!(
                "pendulum state {state:?}: expected finite [theta, theta_dot]"
            )));
        }
        [self.theta, self.theta_dot] = state;
        Ok(())
    }

    /// Writes the observation of the current state.
    pub fn observe(&self, obs: &mut [f64]) {
        let (s, c) = self.theta.sin_cos();
        obs[0] = c as f32 as f64;
        obs[1] = s as f32 as f64;
        obs[2] = self.theta_dot as f32 as f64;
    }
}

impl Env for Pendulum {
    fn observation_space(&self) -> &BoxSpace {
        &self.observation_space
    }

    fn action_space(&self) -> &BoxSpace {
        &self.action_space
    }

    fn reward_terms(&self) -> &'static [&'static str] {
        &["reward_cost"]
    }

    fn observation_names(&self) -> Vec<String> {
        ["cos_theta", "sin_theta", "theta_dot"]
            .map(String::from)
            .to_vec()
    }

    fn reset_into(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = rng_from_seed(s);
        }
        self.theta = uniform(&mut self.rng, -PENDULUM_RESET_ANGLE, PENDULUM_RESET_ANGLE);
        self.theta_dot = uniform(&mut self.rng, -PENDULUM_RESET_SPEED, PENDULUM_RESET_SPEED);
        self.observe(obs);
        Ok(())
    }

    #[inline]
    fn step_into(
        &mut self,
        action: &[f64],
        obs: &mut [f64],
        terms: &mut [f64],
    ) -> Result<StepInfo, EnvError> {
        validate_action(&self.action_space, action)?;
        // The reference holds the action as float32 and does its torque arithmetic in float32.
        let max = PENDULUM_MAX_TORQUE as f32;
        let u = (action[0] as f32).clamp(-max, max);
        let th = self.theta;
        let thdot = self.theta_dot;
        let torque_cost = (PENDULUM_TORQUE_COST as f32 * (u * u)) as f64;
        let cost = angle_normalize(th).powi(2) + PENDULUM_SPEED_COST * thdot * thdot + torque_cost;
        let g = PENDULUM_G;
        let l = PENDULUM_LENGTH;
        let torque_accel = ((3.0 / (PENDULUM_MASS * l * l)) as f32 * u) as f64;
        let new_thdot = thdot + (3.0 * g / (2.0 * l) * th.sin() + torque_accel) * PENDULUM_DT;
        let new_thdot = new_thdot.clamp(-PENDULUM_MAX_SPEED, PENDULUM_MAX_SPEED);
        self.theta = th + new_thdot * PENDULUM_DT;
        self.theta_dot = new_thdot;
        self.observe(obs);
        terms[0] = -cost;
        Ok(StepInfo {
            reward: -cost,
            terminated: false,
            truncated: false,
            success: None,
        })
    }

    fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            state: vec![self.theta, self.theta_dot],
            rng: self.rng.clone(),
            elapsed: 0,
            engine: None,
        }
    }

    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        let [theta, theta_dot] = snapshot.state[..] else {
            return Err(EnvError::BadState(format!(
                "pendulum snapshot has {} values: expected 2",
                snapshot.state.len()
            )));
        };
        self.set_state([theta, theta_dot])?;
        self.rng = snapshot.rng.clone();
        Ok(())
    }

    fn scene(&self) -> Option<crate::Scene<'_>> {
        // theta = 0 is upright; the rod (1 m) swings in the x-z plane about the pivot.
        let bob = [self.theta.sin(), 0.0, self.theta.cos()];
        Some(crate::Scene {
            robot: None,
            markers: vec![
                crate::Marker {
                    name: "pivot",
                    shape: crate::MarkerShape::Point([0.0; 3]),
                    radius: 0.04,
                    rgba: [0.5, 0.5, 0.5, 1.0],
                    trail: false,
                },
                crate::Marker {
                    name: "rod",
                    shape: crate::MarkerShape::Segment([0.0; 3], bob),
                    radius: 0.03,
                    rgba: [0.78, 0.31, 0.24, 1.0],
                    trail: false,
                },
                crate::Marker {
                    name: "bob",
                    shape: crate::MarkerShape::Point(bob),
                    radius: 0.08,
                    rgba: [0.24, 0.24, 0.78, 1.0],
                    trail: true,
                },
            ],
            series: vec![("theta", angle_normalize(self.theta))],
        })
    }
}

/// Registry entry: `pendulum` (alias `Pendulum-v1`), no parameters.
pub(crate) fn registration() -> crate::Registration {
    crate::Registration::new("pendulum", |params| {
        let bound = crate::ParamReader::new("pendulum", params).finish()?;
        let mut preset = toml::Table::new();
        for (k, v) in [
            ("total_steps", toml::Value::Integer(20_000)),
            ("learning_starts", toml::Value::Integer(2_000)),
            ("actor_lr", toml::Value::Float(1e-3)),
            ("critic_lr", toml::Value::Float(1e-3)),
            ("alpha_lr", toml::Value::Float(1e-3)),
            ("eval_interval", toml::Value::Integer(1_000)),
            ("log_interval", toml::Value::Integer(500)),
            ("checkpoint_interval", toml::Value::Integer(5_000)),
        ] {
            preset.insert(k.into(), v);
        }
        preset.insert(
            "hidden".into(),
            toml::Value::Array(vec![toml::Value::Integer(128), toml::Value::Integer(128)]),
        );
        Ok(crate::EnvSpec {
            id: "pendulum".into(),
            aliases: vec!["Pendulum-v1".into()],
            summary: "Gymnasium's Pendulum-v1 swing-up, exactly".into(),
            source: "built in (crates/envs/src/pendulum.rs)".into(),
            obs_dim: 3,
            act_dim: 1,
            max_episode_steps: PENDULUM_MAX_EPISODE_STEPS,
            reward_threshold: Some(PENDULUM_REWARD_THRESHOLD),
            success_threshold: None,
            physics: bound.clone(),
            params: bound,
            sources: Vec::new(),
            preset,
            sac_v_reward_scale: 5.0,
            constructor: std::sync::Arc::new(|| {
                Ok(Box::new(crate::TimeLimit::new(
                    Pendulum::new(),
                    PENDULUM_MAX_EPISODE_STEPS,
                )))
            }),
        })
    })
    .with_aliases(&["Pendulum-v1"])
    .with_reference(crate::golden::PENDULUM_REFERENCE)
}
