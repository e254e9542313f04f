//! The training loop: [`learn`] iterates a [`Trainer`] up to a step budget and lets
//! [`Callback`]s watch each iteration — stable-baselines3's `learn(callback=…)`.
//!
//! What a run does besides learning is a callback ([`crate::callbacks`]): the progress log,
//! periodic evaluation with best-policy save, checkpoints, stopping on request. A callback can
//! stop the run (Ctrl-C, a pruned trial, a target reached); [`learn`] then calls every
//! callback's [`Callback::on_end`] (where the checkpoint is written) and returns why it
//! stopped. An error in training (a diverged loss, an environment failure) ends the loop at
//! once and calls no `on_end`, so the last checkpoint written is the last good one.

use crate::trainer::{IterationLog, TrainError, Trainer};
use env::Env;

/// What a callback wants after an iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Go on training.
    Continue,
    /// Stop the run now (its `on_end`s still run).
    Stop,
}

/// Why [`learn`] returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The step budget was reached.
    Budget,
    /// A callback asked to stop.
    Requested,
}

/// An error of a run: training failed, or a callback did.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// The learner failed (diverged, environment error).
    #[error(transparent)]
    Train(#[from] TrainError),
    /// A callback failed (a log or policy could not be written, an evaluation failed).
    #[error("{0}")]
    Callback(String),
}

impl LearnError {
    /// A callback's failure, with what it was doing.
    pub fn callback(context: impl std::fmt::Display, error: impl std::fmt::Display) -> Self {
        LearnError::Callback(format!("{context}: {error}"))
    }
}

/// A hook into [`learn`]. Each method sees the trainer as it is at that point.
pub trait Callback<E: Env> {
    /// Before the first iteration.
    fn on_start(&mut self, _trainer: &Trainer<E>) -> Result<(), LearnError> {
        Ok(())
    }

    /// After each iteration, with its log; `total` is the run's step budget.
    fn on_iteration(
        &mut self,
        trainer: &Trainer<E>,
        log: &IterationLog,
        total: u64,
    ) -> Result<Control, LearnError>;

    /// When the run ends without error: at the budget or when a callback stopped it.
    fn on_end(&mut self, _trainer: &Trainer<E>, _stop: Stop) -> Result<(), LearnError> {
        Ok(())
    }
}

/// What a run ended with.
#[derive(Clone, Debug)]
pub struct Learned {
    /// Why it stopped.
    pub stop: Stop,
    /// The last iteration's log (default if no iteration ran).
    pub last: IterationLog,
}

/// Trains until `trainer` has taken `total` environment steps or a callback stops it; every
/// callback sees every iteration, in the order given.
pub fn learn<E: Env>(
    trainer: &mut Trainer<E>,
    total: u64,
    callbacks: &mut [&mut dyn Callback<E>],
) -> Result<Learned, LearnError> {
    for c in callbacks.iter_mut() {
        c.on_start(trainer)?;
    }
    let mut last = IterationLog::default();
    let mut stop = Stop::Budget;
    while trainer.num_timesteps() < total {
        let log = trainer.iterate()?;
        let mut wants_stop = false;
        for c in callbacks.iter_mut() {
            wants_stop |= c.on_iteration(trainer, &log, total)? == Control::Stop;
        }
        last = log;
        if wants_stop && trainer.num_timesteps() < total {
            stop = Stop::Requested;
            break;
        }
    }
    for c in callbacks.iter_mut() {
        c.on_end(trainer, stop)?;
    }
    Ok(Learned { stop, last })
}
