//! The rollout buffer: what one rollout collected, and GAE(λ) over it (spec §5).
//!
//! Truncated episodes are bootstrapped the way stable-baselines3 does it: the environment's
//! final observation is valued by the critic and γ·V(s_final) is added to the last reward,
//! after which the episode boundary cuts the advantage recursion like a termination does.

/// Transitions of `n_envs` environments over `n_steps` steps, indexed `[step][env]`.
#[derive(Clone, Debug, Default)]
pub struct RolloutBuffer {
    /// Steps per environment.
    pub n_steps: usize,
    /// Environments.
    pub n_envs: usize,
    /// Normalised observations fed to the policy, `obs_dim` per transition.
    pub observations: Vec<f32>,
    /// Distribution-space actions, `act_dim` per transition.
    pub actions: Vec<f32>,
    /// Rewards, with the truncation bootstrap added.
    pub rewards: Vec<f32>,
    /// The episode ended at this step (terminated or truncated).
    pub dones: Vec<bool>,
    /// Critic values of the observations.
    pub values: Vec<f32>,
    /// Log-probabilities of the actions under the rollout policy.
    pub log_probs: Vec<f32>,
    /// GAE advantages, filled by [`RolloutBuffer::compute_advantages`].
    pub advantages: Vec<f32>,
    /// Value targets: advantages + values.
    pub returns: Vec<f32>,
}

impl RolloutBuffer {
    /// An empty buffer for a rollout of `n_steps × n_envs` transitions.
    pub fn new(n_steps: usize, n_envs: usize) -> Self {
        RolloutBuffer {
            n_steps,
            n_envs,
            ..Default::default()
        }
    }

    /// Empties the buffer, keeping its allocations.
    pub fn clear(&mut self) {
        self.observations.clear();
        self.actions.clear();
        self.rewards.clear();
        self.dones.clear();
        self.values.clear();
        self.log_probs.clear();
        self.advantages.clear();
        self.returns.clear();
    }

    /// Number of transitions stored.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// GAE(λ): `last_values` are the critic's values of the observations after the last step
    /// (for environments whose episode did not end there).
    pub fn compute_advantages(&mut self, last_values: &[f32], gamma: f32, gae_lambda: f32) {
        let n = self.n_envs;
        let len = self.len();
        self.advantages = vec![0.0; len];
        let mut last_gae = vec![0.0f32; n];
        for t in (0..len / n).rev() {
            for e in 0..n {
                let i = t * n + e;
                let next_value = if (t + 1) * n < len {
                    self.values[i + n]
                } else {
                    last_values[e]
                };
                let not_done = if self.dones[i] { 0.0 } else { 1.0 };
                let delta = self.rewards[i] + gamma * next_value * not_done - self.values[i];
                last_gae[e] = delta + gamma * gae_lambda * not_done * last_gae[e];
                self.advantages[i] = last_gae[e];
            }
        }
        self.returns = self
            .advantages
            .iter()
            .zip(&self.values)
            .map(|(a, v)| a + v)
            .collect();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One environment, four steps: a truncation after step 1 (bootstrap already in the
    /// reward), a termination after step 3; the last value bootstraps nothing.
    #[test]
    fn gae_matches_a_hand_computed_sequence() {
        let (g, l) = (0.9f32, 0.8f32);
        let v_final = 2.0; // critic value of the truncated episode's final observation
        let mut buf = RolloutBuffer::new(4, 1);
        buf.rewards = vec![1.0, 0.5 + g * v_final, 0.0, 2.0];
        buf.dones = vec![false, true, false, true];
        buf.values = vec![0.3, 0.6, 0.1, 0.4];
        buf.compute_advantages(&[5.0], g, l);
        let d3 = 2.0 - 0.4; // terminal: no next value
        let a3 = d3;
        let d2 = 0.0 + g * 0.4 - 0.1;
        let a2 = d2 + g * l * a3;
        let d1 = 0.5 + g * v_final - 0.6; // episode boundary: no next value, bootstrap in reward
        let a1 = d1;
        let d0 = 1.0 + g * 0.6 - 0.3;
        let a0 = d0 + g * l * a1;
        let want = [a0, a1, a2, a3];
        for (got, want) in buf.advantages.iter().zip(want) {
            assert!(
                (got - want).abs() < 1e-6,
                "{:?} vs {want:?}",
                buf.advantages
            );
        }
        for ((r, w), v) in buf.returns.iter().zip(want).zip(&buf.values) {
            assert!((r - (w + v)).abs() < 1e-6);
        }
    }

    #[test]
    fn the_last_value_bootstraps_an_unfinished_episode_per_environment() {
        let mut buf = RolloutBuffer::new(1, 2);
        buf.rewards = vec![1.0, 1.0];
        buf.dones = vec![false, true];
        buf.values = vec![0.0, 0.0];
        buf.compute_advantages(&[10.0, 10.0], 0.5, 1.0);
        assert_eq!(buf.advantages, vec![6.0, 1.0]);
    }
}
