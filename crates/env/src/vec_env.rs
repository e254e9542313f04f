//! `VecEnv`: N environments stepped together, in parallel on rayon, with auto-reset.
//!
//! Like stable-baselines3's vectorised environments: when an episode ends, its final
//! observation is kept (for bootstrapping a truncated episode) and the environment is reset at
//! once, so [`VecEnv::observations`] always holds the observations to act on next. Each
//! environment is independent, so the results do not depend on the number of threads: stepping
//! the `VecEnv` is bit-identical to stepping the environments one by one.

use crate::api::{Env, EnvError, Outcome, Transition, check_action};
use crate::seeding::derive_seed;
use rayon::prelude::*;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Summary of one finished episode, like stable-baselines3's `Monitor`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeInfo {
    /// Sum of the episode's rewards.
    pub episode_return: f64,
    /// Number of steps.
    pub length: u32,
    /// How it ended.
    pub outcome: Outcome,
}

/// A [`VecEnv`] between steps, for checkpoints that resume bit for bit.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VecEnvState {
    /// Each environment's own state ([`Env::save_state`]).
    pub envs: Vec<serde_json::Value>,
    /// The observations to act on next.
    pub observations: Vec<f32>,
    /// Each running episode's return and length so far.
    pub running: Vec<(f64, u32)>,
}

/// One environment and what its last step produced.
struct Slot<E> {
    env: E,
    last: Transition,
    running_return: f64,
    running_length: u32,
    finished: Option<EpisodeInfo>,
}

/// A vector of environments of one kind, stepped as a batch.
pub struct VecEnv<E> {
    slots: Vec<Slot<E>>,
    obs_dim: usize,
    act_dim: usize,
    observations: Vec<f32>,
    final_observations: Vec<f32>,
    pool: Option<Arc<rayon::ThreadPool>>,
    last_batch: Duration,
}

/// Below this much work per batch, handing blocks to other threads costs more than it saves
/// (a sleeping worker takes tens of microseconds to wake), so the batch runs on the caller.
const PARALLEL_THRESHOLD: Duration = Duration::from_micros(100);

/// From this much work per environment and step, each environment is its own task.
const HEAVY_STEP: Duration = Duration::from_micros(200);

impl<E: Env> VecEnv<E> {
    /// Wraps `envs` (at least one) and resets environment `i` with `derive_seed(seed, i)`.
    pub fn new(envs: Vec<E>, seed: u64) -> Result<Self, EnvError> {
        let first = envs.first().ok_or(EnvError::NoEnvironments)?;
        let obs_dim = first.spec().observation.dim();
        let act_dim = first.spec().action.dim();
        let n = envs.len();
        let mut vec_env = VecEnv {
            slots: envs
                .into_iter()
                .map(|env| Slot {
                    env,
                    last: Transition::new(0.0, None),
                    running_return: 0.0,
                    running_length: 0,
                    finished: None,
                })
                .collect(),
            obs_dim,
            act_dim,
            observations: vec![0.0; n * obs_dim],
            final_observations: vec![0.0; n * obs_dim],
            pool: None,
            last_batch: Duration::ZERO,
        };
        vec_env.reset(seed)?;
        Ok(vec_env)
    }

    /// Steps on a dedicated pool of `threads` rayon threads instead of the global pool.
    pub fn with_threads(mut self, threads: usize) -> Result<Self, rayon::ThreadPoolBuildError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        self.pool = Some(Arc::new(pool));
        Ok(self)
    }

    /// Resets every environment, environment `i` with seed `derive_seed(seed, i)`.
    pub fn reset(&mut self, seed: u64) -> Result<(), EnvError> {
        for (i, (slot, obs)) in self
            .slots
            .iter_mut()
            .zip(self.observations.chunks_exact_mut(self.obs_dim))
            .enumerate()
        {
            slot.env.reset(Some(derive_seed(seed, i as u64)), obs)?;
            slot.running_return = 0.0;
            slot.running_length = 0;
            slot.finished = None;
            slot.last = Transition::new(0.0, None);
        }
        Ok(())
    }

    /// The state between steps, if every environment can save its own (see [`VecEnvState`]).
    pub fn save_state(&self) -> Option<VecEnvState> {
        Some(VecEnvState {
            envs: self
                .slots
                .iter()
                .map(|s| s.env.save_state())
                .collect::<Option<_>>()?,
            observations: self.observations.clone(),
            running: self
                .slots
                .iter()
                .map(|s| (s.running_return, s.running_length))
                .collect(),
        })
    }

    /// Restores a state from [`VecEnv::save_state`] of a `VecEnv` of the same environments.
    pub fn load_state(&mut self, state: VecEnvState) -> Result<(), EnvError> {
        let n = self.slots.len();
        if state.envs.len() != n
            || state.running.len() != n
            || state.observations.len() != n * self.obs_dim
        {
            return Err(EnvError::State {
                env: format!("{n} × {}", self.slots[0].env.spec().name),
                message: format!("the saved state holds {} environments", state.envs.len()),
            });
        }
        for ((slot, saved), (ret, len)) in self.slots.iter_mut().zip(state.envs).zip(state.running)
        {
            slot.env.load_state(saved)?;
            slot.running_return = ret;
            slot.running_length = len;
            slot.finished = None;
            slot.last = Transition::new(0.0, None);
        }
        self.observations = state.observations;
        Ok(())
    }

    /// Number of environments.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// Dimension of one observation.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Dimension of one action.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// Takes the environments back, in order.
    pub fn into_envs(self) -> Vec<E> {
        self.slots.into_iter().map(|s| s.env).collect()
    }

    /// The environments, in order.
    pub fn envs(&self) -> impl ExactSizeIterator<Item = &E> {
        self.slots.iter().map(|s| &s.env)
    }

    /// The observations to act on next, `num_envs × obs_dim`, row per environment.
    pub fn observations(&self) -> &[f32] {
        &self.observations
    }

    /// Steps environment `i` with `actions[i·act_dim..(i+1)·act_dim]`, all in parallel.
    ///
    /// Every action is checked before any environment moves, so an error leaves all of them
    /// untouched.
    pub fn step(&mut self, actions: &[f32]) -> Result<(), EnvError> {
        let n = self.slots.len();
        if actions.len() != n * self.act_dim {
            return Err(EnvError::ActionLength {
                env: format!("{n} × {}", self.slots[0].env.spec().name),
                expected: n * self.act_dim,
                got: actions.len(),
            });
        }
        for (slot, action) in self.slots.iter().zip(actions.chunks_exact(self.act_dim)) {
            check_action(slot.env.spec(), action)?;
        }
        let (obs_dim, act_dim) = (self.obs_dim, self.act_dim);
        let threads = self
            .pool
            .as_ref()
            .map_or_else(rayon::current_num_threads, |p| p.current_num_threads());
        // Contiguous blocks, one per thread: per-step work is far below rayon's task overhead.
        let block = n.div_ceil(threads.max(1));
        let blocks = self
            .slots
            .chunks_mut(block)
            .zip(self.observations.chunks_mut(block * obs_dim))
            .zip(self.final_observations.chunks_mut(block * obs_dim))
            .zip(actions.chunks(block * act_dim))
            .map(|(((slots, obs), finals), actions)| Block {
                slots,
                obs,
                finals,
                actions,
                obs_dim,
                act_dim,
            });
        let mut results: Vec<Result<(), EnvError>> = vec![Ok(()); n.div_ceil(block)];
        // Whether to go parallel is decided from the last batch's duration; either way each
        // environment steps exactly as it would alone, so the results do not depend on it.
        let started = Instant::now();
        if threads <= 1 || self.last_batch < PARALLEL_THRESHOLD {
            for (b, r) in blocks.zip(&mut results) {
                *r = b.step();
            }
        } else if self.last_batch / n as u32 >= HEAVY_STEP {
            // Steps as long as footstep3d's vary (a fall ends one early, a reset rebuilds the
            // world): one task per environment, so a thread that is done takes the next one
            // instead of waiting for a fixed block.
            drop(blocks);
            let slots = self.slots.par_iter_mut();
            let work = slots
                .zip(self.observations.par_chunks_mut(obs_dim))
                .zip(self.final_observations.par_chunks_mut(obs_dim))
                .zip(actions.par_chunks(act_dim))
                .with_max_len(1)
                .map(|(((slot, obs), fin), action)| step_slot(slot, action, obs, fin));
            results = match &self.pool {
                Some(pool) => pool.install(|| work.collect()),
                None => work.collect(),
            };
        } else {
            let jobs = blocks.zip(results.iter_mut());
            match &self.pool {
                Some(pool) => pool.in_place_scope(|scope| step_blocks(scope, jobs)),
                None => rayon::in_place_scope(|scope| step_blocks(scope, jobs)),
            }
        }
        // A sequential batch's time is the work; a parallel one's is the work per thread.
        let sequential = threads <= 1 || self.last_batch < PARALLEL_THRESHOLD;
        let elapsed = started.elapsed();
        self.last_batch = if sequential {
            elapsed
        } else {
            elapsed * threads as u32
        };
        results.into_iter().collect()
    }

    /// What each environment's last step returned.
    pub fn transitions(&self) -> impl ExactSizeIterator<Item = &Transition> {
        self.slots.iter().map(|s| &s.last)
    }

    /// The last observation of the episode that environment `i` just finished, if it did
    /// (its current observation is already the next episode's first).
    pub fn final_observation(&self, i: usize) -> Option<&[f32]> {
        self.slots[i]
            .last
            .done()
            .then(|| &self.final_observations[i * self.obs_dim..(i + 1) * self.obs_dim])
    }

    /// The episodes that ended in the last step, as (environment index, summary).
    pub fn finished_episodes(&self) -> impl Iterator<Item = (usize, &EpisodeInfo)> {
        self.slots
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.finished.as_ref().map(|e| (i, e)))
    }
}

/// Steps the blocks, the first on the calling thread and the rest on the pool, so one
/// thread's share of the work never waits for a worker to wake up.
fn step_blocks<'a, E: Env + 'a>(
    scope: &rayon::Scope<'a>,
    mut jobs: impl Iterator<Item = (Block<'a, E>, &'a mut Result<(), EnvError>)>,
) {
    let first = jobs.next();
    for (block, result) in jobs {
        scope.spawn(move |_| *result = block.step());
    }
    if let Some((block, result)) = first {
        *result = block.step();
    }
}

/// A contiguous run of environments with their slices of the batch buffers.
struct Block<'a, E> {
    slots: &'a mut [Slot<E>],
    obs: &'a mut [f32],
    finals: &'a mut [f32],
    actions: &'a [f32],
    obs_dim: usize,
    act_dim: usize,
}

impl<E: Env> Block<'_, E> {
    fn step(self) -> Result<(), EnvError> {
        for (((slot, obs), fin), action) in self
            .slots
            .iter_mut()
            .zip(self.obs.chunks_exact_mut(self.obs_dim))
            .zip(self.finals.chunks_exact_mut(self.obs_dim))
            .zip(self.actions.chunks_exact(self.act_dim))
        {
            step_slot(slot, action, obs, fin)?;
        }
        Ok(())
    }
}

/// Steps one environment and auto-resets it when its episode ends.
fn step_slot<E: Env>(
    slot: &mut Slot<E>,
    action: &[f32],
    obs: &mut [f32],
    fin: &mut [f32],
) -> Result<(), EnvError> {
    let t = slot.env.step(action, obs)?;
    slot.last = t;
    slot.running_return += f64::from(t.reward);
    slot.running_length += 1;
    slot.finished = None;
    if t.done() {
        slot.finished = Some(EpisodeInfo {
            episode_return: slot.running_return,
            length: slot.running_length,
            outcome: t.outcome.unwrap_or(Outcome::Timeout),
        });
        slot.running_return = 0.0;
        slot.running_length = 0;
        fin.copy_from_slice(obs);
        slot.env.reset(None, obs)?;
    }
    Ok(())
}
