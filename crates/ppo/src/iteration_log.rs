//! What one PPO iteration logged ([`crate::Trainer::iterate`]'s result).

/// What one iteration logged: stable-baselines3's `rollout/`, `train/` and `time/` figures.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct IterationLog {
    /// Environment steps so far.
    pub timesteps: u64,
    /// Iterations so far.
    pub iteration: u64,
    /// Mean return of the last 100 episodes.
    pub ep_rew_mean: f64,
    /// Mean length of the last 100 episodes.
    pub ep_len_mean: f64,
    /// Share of successes among the last 100 episodes.
    pub success_rate: f64,
    /// Share of simulation blow-ups among the last 100 episodes.
    pub blowup_rate: f64,
    /// Share of falls among the last 100 episodes.
    pub fall_rate: f64,
    /// Mean clipped-surrogate loss.
    pub policy_gradient_loss: f64,
    /// Mean value loss.
    pub value_loss: f64,
    /// Mean entropy loss (−entropy): over every minibatch with an entropy bonus, over each
    /// epoch's first minibatch without.
    pub entropy_loss: f64,
    /// Mean approximate KL divergence between the rollout and the updated policy.
    pub approx_kl: f64,
    /// Share of samples whose ratio was clipped.
    pub clip_fraction: f64,
    /// The last minibatch's total loss.
    pub loss: f64,
    /// 1 − Var(returns − values) / Var(returns) over the rollout.
    pub explained_variance: f64,
    /// Learning rate used in this update.
    pub learning_rate: f64,
    /// Clip range used in this update.
    pub clip_range: f64,
    /// Environment steps per second of wall time over the whole run so far.
    pub fps: f64,
    /// Seconds spent collecting this rollout.
    pub time_rollout: f64,
    /// Seconds spent in this update.
    pub time_update: f64,
    /// Mean global gradient norm before clipping.
    pub grad_norm: f64,
    /// Whether the target KL stopped the epochs early.
    pub early_stopped: bool,
    /// Wall seconds of training so far, resumed runs' earlier sessions and evaluations
    /// included.
    pub time_elapsed: f64,
    /// Minibatch steps this update took.
    pub minibatches: u64,
}

impl IterationLog {
    /// The last training episodes (up to 100) in words.
    pub fn episodes_summary(&self) -> String {
        if self.ep_rew_mean.is_finite() {
            format!(
                "last 100 episodes: return {:.2}, success {:.3}",
                self.ep_rew_mean, self.success_rate
            )
        } else {
            "no training episode finished".to_string()
        }
    }
}
