//! Gymnasium's `Pendulum-v1`, exactly: a task with known results to validate learners on.
//!
//! State (θ, θ̇) with θ = 0 upright; observation (cos θ, sin θ, θ̇); action a torque in
//! [−2, 2]; reward −(θ² + 0.1·θ̇² + 0.001·u²) with θ normalised to [−π, π); never terminates,
//! truncated after 200 steps. Dynamics as gymnasium: semi-implicit Euler with dt = 0.05,
//! g = 10, m = l = 1, speed clipped to ±8.

use crate::api::{
    BoxSpace, Env, EnvError, EnvSpec, Outcome, Transition, check_action, check_observation,
    state_from_json, state_to_json,
};
use crate::seeding::EnvRng;
use rand::{RngExt, SeedableRng};
use std::f64::consts::PI;

const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f64 = 2.0;
const DT: f64 = 0.05;
const G: f64 = 10.0;
const M: f64 = 1.0;
const L: f64 = 1.0;
/// Gymnasium's `TimeLimit` for Pendulum-v1.
pub const PENDULUM_MAX_STEPS: u32 = 200;

/// What each Pendulum observation value is, in order.
pub const PENDULUM_OBSERVATION_LABELS: [&str; 3] = ["cos(theta)", "sin(theta)", "theta_dot"];

/// The inverted pendulum swing-up task.
pub struct Pendulum {
    spec: EnvSpec,
    theta: f64,
    theta_dot: f64,
    steps: u32,
    rng: EnvRng,
}

impl Default for Pendulum {
    fn default() -> Self {
        Self::new()
    }
}

/// Python's `((x + π) % 2π) − π`, which maps to [−π, π).
fn angle_normalize(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

impl Pendulum {
    /// A pendulum seeded with 0 until the first `reset`.
    pub fn new() -> Self {
        Pendulum {
            spec: EnvSpec {
                name: "pendulum".into(),
                observation: BoxSpace {
                    low: vec![-1.0, -1.0, -8.0],
                    high: vec![1.0, 1.0, 8.0],
                },
                action: BoxSpace::uniform(1, -MAX_TORQUE as f32, MAX_TORQUE as f32),
                max_episode_steps: PENDULUM_MAX_STEPS,
            },
            theta: 0.0,
            theta_dot: 0.0,
            steps: 0,
            rng: EnvRng::seed_from_u64(0),
        }
    }

    /// The state (θ, θ̇).
    pub fn state(&self) -> (f64, f64) {
        (self.theta, self.theta_dot)
    }

    /// Sets the state (θ, θ̇), for tests and analysis.
    pub fn set_state(&mut self, theta: f64, theta_dot: f64) {
        self.theta = theta;
        self.theta_dot = theta_dot;
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs[0] = self.theta.cos() as f32;
        obs[1] = self.theta.sin() as f32;
        obs[2] = self.theta_dot as f32;
    }
}

impl Env for Pendulum {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_observation(&self.spec, obs)?;
        if let Some(seed) = seed {
            self.rng = EnvRng::seed_from_u64(seed);
        }
        self.theta = self.rng.random_range(-PI..PI);
        self.theta_dot = self.rng.random_range(-1.0..1.0);
        self.steps = 0;
        self.write_obs(obs);
        Ok(())
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<Transition, EnvError> {
        check_action(&self.spec, action)?;
        check_observation(&self.spec, obs)?;
        if self.steps >= PENDULUM_MAX_STEPS {
            return Err(EnvError::EpisodeOver);
        }
        let u = f64::from(action[0]).clamp(-MAX_TORQUE, MAX_TORQUE);
        let th = self.theta;
        let cost = angle_normalize(th).powi(2) + 0.1 * self.theta_dot.powi(2) + 0.001 * u * u;
        let new_dot = (self.theta_dot
            + (3.0 * G / (2.0 * L) * th.sin() + 3.0 / (M * L * L) * u) * DT)
            .clamp(-MAX_SPEED, MAX_SPEED);
        self.theta = th + new_dot * DT;
        self.theta_dot = new_dot;
        self.steps += 1;
        self.write_obs(obs);
        let outcome = (self.steps >= PENDULUM_MAX_STEPS).then_some(Outcome::Timeout);
        Ok(Transition::new(-cost as f32, outcome))
    }

    fn save_state(&self) -> Option<serde_json::Value> {
        state_to_json(&(self.theta, self.theta_dot, self.steps, &self.rng))
    }

    fn load_state(&mut self, state: serde_json::Value) -> Result<(), EnvError> {
        (self.theta, self.theta_dot, self.steps, self.rng) = state_from_json(&self.spec, state)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_step_matches_the_gymnasium_update_by_hand() {
        let mut env = Pendulum::new();
        let mut obs = [0.0f32; 3];
        env.reset(Some(1), &mut obs).unwrap();
        env.set_state(1.0, 0.5);
        let t = env.step(&[3.0], &mut obs).unwrap(); // clipped to 2.0
        let cost = 1.0 + 0.1 * 0.25 + 0.001 * 4.0;
        assert!((f64::from(t.reward) + cost).abs() < 1e-6);
        let dot = 0.5 + (15.0 * 1.0f64.sin() + 3.0 * 2.0) * 0.05;
        let (th, thd) = env.state();
        assert!((thd - dot).abs() < 1e-12 && (th - (1.0 + dot * 0.05)).abs() < 1e-12);
        assert_eq!(obs, [th.cos() as f32, th.sin() as f32, thd as f32]);
        assert!(!t.done());
    }

    #[test]
    fn speed_is_clipped_and_angle_cost_uses_the_normalised_angle() {
        let mut env = Pendulum::new();
        let mut obs = [0.0f32; 3];
        env.set_state(PI / 2.0 + 4.0 * PI, 7.9); // normalises to π/2
        let t = env.step(&[2.0], &mut obs).unwrap();
        let cost = (PI / 2.0).powi(2) + 0.1 * 7.9 * 7.9 + 0.004;
        assert!((f64::from(t.reward) + cost).abs() < 1e-5);
        assert_eq!(env.state().1, 8.0);
    }

    #[test]
    fn reset_samples_within_gymnasium_bounds_and_truncates_after_200_steps() {
        let mut env = Pendulum::new();
        let mut obs = [0.0f32; 3];
        for seed in 0..100 {
            env.reset(Some(seed), &mut obs).unwrap();
            let (th, thd) = env.state();
            assert!((-PI..PI).contains(&th) && (-1.0..1.0).contains(&thd));
        }
        for i in 1..=200 {
            let t = env.step(&[0.0], &mut obs).unwrap();
            assert_eq!(t.truncated, i == 200);
            assert!(!t.terminated);
        }
        assert_eq!(env.step(&[0.0], &mut obs), Err(EnvError::EpisodeOver));
    }
}
