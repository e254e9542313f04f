//! The PPO loop (spec §5): collect a rollout from a `VecEnv`, compute GAE, and run the
//! clipped-surrogate update over shuffled minibatches — stable-baselines3's algorithm.
//!
//! Reading order: [`Trainer::iterate`] = [`Trainer::collect_rollout`] then
//! [`Trainer::update`]. During a rollout only the actor runs, on the plain (non-autodiff)
//! device; values and log-probabilities of the whole rollout are then computed in large
//! batches before the update, which gives the same numbers as computing them step by step
//! (the policy does not change during a rollout) at a fraction of the per-call overhead.

use crate::adam::HostAdam;
use crate::buffer::RolloutBuffer;
use crate::config::PpoConfig;
use crate::distribution::to_vec;
use crate::grad_clip::clip_global_norm;
use crate::host_ops::helper;
use crate::normalize::ObsNormalizer;
use crate::objective::{Coefficients, Objective, Samples, clipped_surrogate_loss};
use crate::policy::{ActorCritic, PolicySpec};
use burn::module::Module;
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use env::{Env, EpisodeInfo, Outcome, VecEnv};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::collections::VecDeque;
use std::time::Instant;

pub use crate::iteration_log::IterationLog;

/// Episodes kept for the running statistics, as stable-baselines3's `ep_info_buffer`.
const EPISODE_WINDOW: usize = 100;
/// Transitions per batched forward pass outside the minibatch loop.
const EVAL_CHUNK: usize = 8192;

/// Failure of a training run.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Invalid hyperparameters.
    #[error("invalid hyperparameter: {0}")]
    Config(#[from] crate::config::ConfigError),
    /// The environments refused an action.
    #[error(transparent)]
    Env(#[from] env::EnvError),
    /// A loss became NaN or infinite.
    #[error(
        "the {what} became {value} at iteration {iteration}: training diverged (try a lower learning_rate or max_grad_norm)"
    )]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The iteration.
        iteration: u64,
    },
}

/// What one minibatch step measured, for the iteration's log.
struct MinibatchStep {
    terms: crate::objective::Terms,
    /// The entropy loss, when the step computed it.
    entropy_loss: Option<f64>,
    /// The gradients' global norm before clipping.
    grad_norm: f64,
    loss: f64,
}

/// A PPO learner bound to its environments.
pub struct Trainer<E: Env> {
    pub(crate) config: PpoConfig,
    pub(crate) seed: u64,
    pub(crate) device: Device,
    pub(crate) policy: ActorCritic,
    pub(crate) optim: ModuleOptimizer,
    pub(crate) venv: VecEnv<E>,
    pub(crate) normalizer: Option<ObsNormalizer>,
    pub(crate) rng: Xoshiro256PlusPlus,
    buffer: RolloutBuffer,
    final_obs: Vec<(usize, Vec<f32>)>,
    pub(crate) episodes: VecDeque<EpisodeInfo>,
    pub(crate) num_timesteps: u64,
    pub(crate) iteration: u64,
    started: Instant,
    pub(crate) elapsed_before: f64,
    /// Steps behind the initial policy (`--init-from`), recorded in saved policies.
    pub(crate) initial_timesteps: u64,
}

impl<E: Env> Trainer<E> {
    /// A learner with a fresh policy; `seed` fixes the weights, the environments and sampling.
    pub fn new(config: PpoConfig, envs: Vec<E>, seed: u64) -> Result<Self, TrainError> {
        config.validate()?;
        let spec = {
            let s = envs.first().ok_or(env::EnvError::NoEnvironments)?.spec();
            PolicySpec {
                obs_dim: s.observation.dim(),
                act_dim: s.action.dim(),
                net_arch: config.net_arch.clone(),
                activation: config.activation_fn,
                distribution: config.distribution,
                action_low: s.action.low.clone(),
                action_high: s.action.high.clone(),
            }
        };
        let device = config.backend.device().autodiff();
        let policy = ActorCritic::new(spec, seed, &device);
        Self::with_policy(config, envs, seed, policy)
    }

    /// A learner starting from an existing policy (for `--init-from`). The policy's
    /// architecture (net_arch, activation, distribution) replaces the configuration's, so that
    /// [`Trainer::config`] describes the network actually trained.
    pub fn with_policy(
        mut config: PpoConfig,
        envs: Vec<E>,
        seed: u64,
        policy: ActorCritic,
    ) -> Result<Self, TrainError> {
        let spec = policy.spec();
        config.net_arch = spec.net_arch.clone();
        config.activation_fn = spec.activation;
        config.distribution = spec.distribution;
        config.validate()?;
        let device = config.backend.device().autodiff();
        let policy = policy.fork(&device).train();
        let venv = VecEnv::new(envs, seed)?;
        let normalizer = config.normalize.then(|| ObsNormalizer::new(venv.obs_dim()));
        Ok(Trainer {
            buffer: RolloutBuffer::new(config.n_steps, venv.num_envs()),
            optim: HostAdam::module_optimizer(),
            rng: Xoshiro256PlusPlus::seed_from_u64(env::seeding::derive_seed(seed, u64::MAX)),
            config,
            seed,
            device,
            policy,
            venv,
            normalizer,
            final_obs: Vec::new(),
            episodes: VecDeque::with_capacity(EPISODE_WINDOW),
            num_timesteps: 0,
            iteration: 0,
            started: Instant::now(),
            elapsed_before: 0.0,
            initial_timesteps: 0,
        })
    }

    /// Records that the initial policy had been trained `steps` environment steps before this
    /// run (`--init-from`), so the policies this run saves say how many steps are behind them.
    pub fn set_initial_timesteps(&mut self, steps: u64) {
        self.initial_timesteps = steps;
    }

    /// Seconds of training so far, across resumes.
    pub fn elapsed(&self) -> f64 {
        self.elapsed_before + self.started.elapsed().as_secs_f64()
    }

    /// The hyperparameters.
    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    /// Environment steps taken so far.
    pub fn num_timesteps(&self) -> u64 {
        self.num_timesteps
    }

    /// The current policy (on the training device).
    pub fn model(&self) -> &ActorCritic {
        &self.policy
    }

    /// The current policy (networks and normaliser, off the autodiff graph), to act, save or
    /// export.
    pub fn policy(&self) -> crate::saved::Policy {
        crate::saved::Policy::new(
            self.policy.valid(),
            self.normalizer.clone(),
            self.config.backend.device(),
        )
    }

    /// The observation normaliser, if enabled.
    pub fn normalizer(&self) -> Option<&ObsNormalizer> {
        self.normalizer.as_ref()
    }

    /// 1 at the start of training, 0 at `n_timesteps`.
    fn progress_remaining(&self) -> f64 {
        (1.0 - self.num_timesteps as f64 / self.config.n_timesteps as f64).max(0.0)
    }

    /// Normalises (a copy of) observations with the current statistics.
    fn normalized(&self, obs: &[f32]) -> Vec<f32> {
        let mut out = obs.to_vec();
        if let Some(n) = &self.normalizer {
            n.normalize(&mut out);
        }
        out
    }

    /// Collects `n_steps` steps from every environment into the buffer and computes GAE.
    pub fn collect_rollout(&mut self) -> Result<(), TrainError> {
        let n = self.venv.num_envs();
        let (obs_dim, act_dim) = (self.venv.obs_dim(), self.venv.act_dim());
        let inference = self.policy.valid();
        let plain = self.device.clone().inner();
        self.buffer.clear();
        self.final_obs.clear();
        for step in 0..self.config.n_steps {
            if let Some(norm) = &mut self.normalizer {
                norm.update(self.venv.observations());
            }
            let obs = self.normalized(self.venv.observations());
            let obs_t = Tensor::<2>::from_data(TensorData::new(obs.clone(), [n, obs_dim]), &plain);
            let actions = inference.distribution(obs_t).sample(&mut self.rng);
            if let Some(&bad) = actions.iter().find(|a| !a.is_finite()) {
                return Err(TrainError::NonFinite {
                    what: "sampled action",
                    value: f64::from(bad),
                    iteration: self.iteration + 1,
                });
            }
            let env_actions = inference.spec().to_env_actions(&actions);
            self.venv.step(&env_actions)?;
            self.buffer.observations.extend_from_slice(&obs);
            self.buffer.actions.extend_from_slice(&actions);
            for (e, t) in self.venv.transitions().enumerate() {
                self.buffer.rewards.push(t.reward);
                self.buffer.dones.push(t.done());
                if t.truncated {
                    let fin = self.venv.final_observation(e).unwrap_or_default();
                    self.final_obs.push((step * n + e, self.normalized(fin)));
                }
            }
            for (_, info) in self.venv.finished_episodes() {
                if self.episodes.len() == EPISODE_WINDOW {
                    self.episodes.pop_front();
                }
                self.episodes.push_back(*info);
            }
        }
        debug_assert_eq!(self.buffer.actions.len(), self.buffer.len() * act_dim);
        self.num_timesteps += (self.config.n_steps * n) as u64;

        // Values and log-probabilities of the whole rollout under the rollout policy.
        let gamma = self.config.gamma as f32;
        self.buffer.values = self.batched_values(&inference, &self.buffer.observations, obs_dim);
        self.buffer.log_probs = self.batched_log_probs(&inference, obs_dim, act_dim);
        let finals: Vec<f32> = self
            .final_obs
            .iter()
            .flat_map(|(_, o)| o.iter().copied())
            .collect();
        let final_values = self.batched_values(&inference, &finals, obs_dim);
        for ((i, _), v) in self.final_obs.iter().zip(final_values) {
            self.buffer.rewards[*i] += gamma * v;
        }
        let last = self.normalized(self.venv.observations());
        let last_values = self.batched_values(&inference, &last, obs_dim);
        self.buffer
            .compute_advantages(&last_values, gamma, self.config.gae_lambda as f32);
        Ok(())
    }

    fn batched_values(&self, policy: &ActorCritic, obs: &[f32], obs_dim: usize) -> Vec<f32> {
        let plain = self.device.clone().inner();
        obs.chunks(EVAL_CHUNK * obs_dim)
            .flat_map(|chunk| {
                let t = Tensor::<2>::from_data(
                    TensorData::new(chunk.to_vec(), [chunk.len() / obs_dim, obs_dim]),
                    &plain,
                );
                to_vec(&policy.value(t))
            })
            .collect()
    }

    fn batched_log_probs(&self, policy: &ActorCritic, obs_dim: usize, act_dim: usize) -> Vec<f32> {
        let plain = self.device.clone().inner();
        self.buffer
            .observations
            .chunks(EVAL_CHUNK * obs_dim)
            .zip(self.buffer.actions.chunks(EVAL_CHUNK * act_dim))
            .flat_map(|(o, a)| {
                let rows = o.len() / obs_dim;
                let o =
                    Tensor::<2>::from_data(TensorData::new(o.to_vec(), [rows, obs_dim]), &plain);
                let a =
                    Tensor::<2>::from_data(TensorData::new(a.to_vec(), [rows, act_dim]), &plain);
                to_vec(&policy.distribution(o).log_prob(a))
            })
            .collect()
    }

    /// `n_epochs` passes of clipped-surrogate minibatch updates over the buffer.
    pub fn update(&mut self) -> Result<IterationLog, TrainError> {
        let c = &self.config;
        let progress = self.progress_remaining();
        let lr = c.learning_rate.value(progress);
        let clip = c.clip_range.value(progress) as f32;
        let len = self.buffer.len();
        let mut indices: Vec<usize> = (0..len).collect();
        let mut sums = [0.0f64; 6]; // pg, value, entropy, kl, clip fraction, grad norm
        let mut batches = 0usize;
        let mut entropy_samples = 0usize;
        let mut last_loss = 0.0;
        let mut early_stopped = false;
        let (n_epochs, batch_size) = (c.n_epochs, c.batch_size);
        // The networks of each minibatch run on both cores (`host_ops::helper`).
        helper::during(|| -> Result<(), TrainError> {
            'epochs: for _ in 0..n_epochs {
                shuffle(&mut indices, &mut self.rng);
                for (k, mb) in indices.chunks(batch_size).enumerate() {
                    let Some(step) = self.minibatch_step(mb, k == 0, lr, clip)? else {
                        early_stopped = true;
                        break 'epochs;
                    };
                    sums[0] += step.terms.policy_gradient;
                    sums[1] += step.terms.value;
                    if let Some(entropy_loss) = step.entropy_loss {
                        sums[2] += entropy_loss;
                        entropy_samples += 1;
                    }
                    sums[3] += step.terms.approx_kl;
                    sums[4] += step.terms.clip_fraction;
                    sums[5] += step.grad_norm;
                    last_loss = step.loss;
                    batches += 1;
                }
            }
            Ok(())
        })?;
        self.iteration += 1;
        let per = |s: f64| if batches > 0 { s / batches as f64 } else { 0.0 };
        let (ep_rew_mean, ep_len_mean, success_rate) = self.episode_stats();
        let blowup_rate = self.outcome_rate(Outcome::BlowUp);
        let fall_rate = self.outcome_rate(Outcome::Fall);
        Ok(IterationLog {
            timesteps: self.num_timesteps,
            iteration: self.iteration,
            ep_rew_mean,
            ep_len_mean,
            success_rate,
            blowup_rate,
            fall_rate,
            policy_gradient_loss: per(sums[0]),
            value_loss: per(sums[1]),
            entropy_loss: if entropy_samples > 0 {
                sums[2] / entropy_samples as f64
            } else {
                0.0
            },
            approx_kl: per(sums[3]),
            clip_fraction: per(sums[4]),
            loss: last_loss,
            explained_variance: explained_variance(&self.buffer.values, &self.buffer.returns),
            learning_rate: lr,
            clip_range: f64::from(clip),
            grad_norm: per(sums[5]),
            early_stopped,
            minibatches: batches as u64,
            ..Default::default()
        })
    }

    /// One clipped-surrogate step on the minibatch of buffer rows `mb` at learning rate `lr`
    /// and clip range `clip`, the entropy in the loss or, without an entropy bonus, logged when
    /// `first` (of its epoch); `None`, and no step, past 1.5 × `target_kl`.
    fn minibatch_step(
        &mut self,
        mb: &[usize],
        first: bool,
        lr: f64,
        clip: f32,
    ) -> Result<Option<MinibatchStep>, TrainError> {
        let c = &self.config;
        let (obs_dim, act_dim) = (self.venv.obs_dim(), self.venv.act_dim());
        let m = mb.len();
        let gather = |src: &[f32], width: usize| -> Vec<f32> {
            let mut rows = Vec::with_capacity(m * width);
            for &i in mb {
                rows.extend_from_slice(&src[i * width..(i + 1) * width]);
            }
            rows
        };
        let mut adv = gather(&self.buffer.advantages, 1);
        if c.normalize_advantage && m > 1 {
            let mean = adv.iter().sum::<f32>() / m as f32;
            let std = (adv.iter().map(|a| (a - mean).powi(2)).sum::<f32>() / (m - 1) as f32).sqrt();
            adv.iter_mut().for_each(|a| *a = (*a - mean) / (std + 1e-8));
        }
        let obs = Tensor::<2>::from_data(
            TensorData::new(gather(&self.buffer.observations, obs_dim), [m, obs_dim]),
            &self.device,
        );
        let actions = Tensor::<2>::from_data(
            TensorData::new(gather(&self.buffer.actions, act_dim), [m, act_dim]),
            &self.device,
        );
        let (old_log_prob, old_values, returns) = (
            gather(&self.buffer.log_probs, 1),
            gather(&self.buffer.values, 1),
            gather(&self.buffer.returns, 1),
        );
        let (dist, values) = self.policy.distribution_and_value(obs);
        let objective = Objective::new(
            dist.log_prob(actions),
            values,
            Samples {
                old_log_prob: &old_log_prob,
                advantages: &adv,
                returns: &returns,
                old_values: &old_values,
            },
            Coefficients {
                clip,
                clip_vf: c.clip_range_vf.map(|vf| vf as f32),
                vf_coef: c.vf_coef as f32,
            },
        );
        // Without an entropy bonus the entropy is only logged: computed off the graph,
        // so the backward pass skips it, and on each epoch's first minibatch only (a
        // Beta entropy costs as much as the rest of the loss). The loss and its
        // gradients are the same.
        let entropy_loss = if c.ent_coef != 0.0 {
            Some(dist.entropy().mean().neg())
        } else {
            first.then(|| dist.without_autodiff().entropy().mean().neg())
        };
        let mut loss = objective.loss.clone();
        if let Some(entropy_loss) = &entropy_loss
            && c.ent_coef != 0.0
        {
            loss = loss + entropy_loss.clone().mul_scalar(c.ent_coef);
        }

        // Backward first: reading values out of the graph before it would consume its tape.
        let mut grads = GradientsParams::from_grads(loss.backward(), &self.policy);
        let terms = objective.terms();
        let loss_v = f64::from(loss.into_scalar::<f32>());
        if !loss_v.is_finite() {
            return Err(TrainError::NonFinite {
                what: "loss",
                value: loss_v,
                iteration: self.iteration + 1,
            });
        }
        // As stable-baselines3: past 1.5 × target_kl this minibatch's step is not taken.
        if let Some(target) = c.target_kl
            && terms.approx_kl > 1.5 * target
        {
            return Ok(None);
        }
        let grad_norm = clip_global_norm(&self.policy, &mut grads, c.max_grad_norm);
        // A non-finite norm would slip past the clipping and poison every weight.
        if !grad_norm.is_finite() {
            return Err(TrainError::NonFinite {
                what: "gradient norm",
                value: grad_norm,
                iteration: self.iteration + 1,
            });
        }
        self.policy = self.optim.step(lr, self.policy.clone(), grads);
        Ok(Some(MinibatchStep {
            terms,
            entropy_loss: entropy_loss.map(|e| f64::from(e.into_scalar::<f32>())),
            grad_norm,
            loss: loss_v,
        }))
    }

    /// The clipped surrogate loss of the current policy on the whole rollout buffer, with the
    /// advantages normalised over the buffer: 0 right after a rollout (every ratio is 1), and
    /// lower after an update that improved the policy on this data.
    pub fn surrogate_loss(&self) -> f64 {
        let m = self.buffer.len();
        let mut adv = self.buffer.advantages.clone();
        let mean = adv.iter().sum::<f32>() / m as f32;
        let std =
            (adv.iter().map(|a| (a - mean).powi(2)).sum::<f32>() / (m.max(2) - 1) as f32).sqrt();
        adv.iter_mut().for_each(|a| *a = (*a - mean) / (std + 1e-8));
        let adv = Tensor::<1>::from_data(TensorData::new(adv, [m]), &self.device);
        let ratio = self.log_ratio_tensor().exp();
        let clip = self.config.clip_range.value(self.progress_remaining()) as f32;
        f64::from(clipped_surrogate_loss(ratio, adv, clip).into_scalar::<f32>())
    }

    /// Per rollout sample, ln π(a|s) under the current policy minus the log-probability
    /// stored when the action was sampled: all 0 right after a rollout.
    pub fn rollout_log_ratios(&self) -> Vec<f32> {
        crate::distribution::to_vec(&self.log_ratio_tensor())
    }

    fn log_ratio_tensor(&self) -> Tensor<1> {
        let m = self.buffer.len();
        let (obs_dim, act_dim) = (self.venv.obs_dim(), self.venv.act_dim());
        let device = self.device.clone();
        let obs = Tensor::<2>::from_data(
            TensorData::new(self.buffer.observations.clone(), [m, obs_dim]),
            &device,
        );
        let actions = Tensor::<2>::from_data(
            TensorData::new(self.buffer.actions.clone(), [m, act_dim]),
            &device,
        );
        let old =
            Tensor::<1>::from_data(TensorData::new(self.buffer.log_probs.clone(), [m]), &device);
        self.policy.distribution(obs).log_prob(actions) - old
    }

    /// One rollout and one update, timed.
    pub fn iterate(&mut self) -> Result<IterationLog, TrainError> {
        let t0 = Instant::now();
        self.collect_rollout()?;
        let t1 = Instant::now();
        let mut log = self.update()?;
        log.time_rollout = (t1 - t0).as_secs_f64();
        log.time_update = t1.elapsed().as_secs_f64();
        log.time_elapsed = self.elapsed();
        log.fps = self.num_timesteps as f64 / log.time_elapsed;
        Ok(log)
    }

    /// The share of `outcome` among the last 100 episodes (NaN before the first one ends).
    pub fn outcome_rate(&self, outcome: Outcome) -> f64 {
        let n = self
            .episodes
            .iter()
            .filter(|e| e.outcome == outcome)
            .count();
        n as f64 / self.episodes.len() as f64
    }

    /// Mean return, mean length and success rate of the last 100 episodes.
    pub fn episode_stats(&self) -> (f64, f64, f64) {
        let k = self.episodes.len();
        if k == 0 {
            return (f64::NAN, f64::NAN, f64::NAN);
        }
        let k = k as f64;
        (
            self.episodes.iter().map(|e| e.episode_return).sum::<f64>() / k,
            self.episodes
                .iter()
                .map(|e| f64::from(e.length))
                .sum::<f64>()
                / k,
            self.episodes
                .iter()
                .filter(|e| e.outcome == Outcome::Success)
                .count() as f64
                / k,
        )
    }
}

/// Fisher–Yates shuffle with our generator (portable and reproducible).
fn shuffle(v: &mut [usize], rng: &mut Xoshiro256PlusPlus) {
    use rand::RngExt;
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}

/// 1 − Var(y − ŷ) / Var(y); NaN when the targets have no variance.
pub fn explained_variance(predicted: &[f32], targets: &[f32]) -> f64 {
    let n = targets.len() as f64;
    let mean = |it: &mut dyn Iterator<Item = f64>| it.sum::<f64>() / n;
    let var = |xs: &dyn Fn(usize) -> f64| {
        let m = mean(&mut (0..targets.len()).map(xs));
        (0..targets.len()).map(|i| (xs(i) - m).powi(2)).sum::<f64>() / n
    };
    let var_y = var(&|i| f64::from(targets[i]));
    let var_res = var(&|i| f64::from(targets[i] - predicted[i]));
    if var_y == 0.0 {
        f64::NAN
    } else {
        1.0 - var_res / var_y
    }
}
