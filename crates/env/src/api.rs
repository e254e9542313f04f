//! The gym-like environment interface: spaces, transitions, outcomes and errors.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A box space: one closed interval per dimension.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxSpace {
    /// Lower bound of each dimension.
    pub low: Vec<f32>,
    /// Upper bound of each dimension.
    pub high: Vec<f32>,
}

impl BoxSpace {
    /// A space of `dim` dimensions, all in [`low`, `high`].
    pub fn uniform(dim: usize, low: f32, high: f32) -> Self {
        BoxSpace {
            low: vec![low; dim],
            high: vec![high; dim],
        }
    }

    /// The number of dimensions.
    pub fn dim(&self) -> usize {
        self.low.len()
    }
}

/// What an environment offers a learner: its name, spaces and episode length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvSpec {
    /// Short name, as the command line spells it (`footstep2d`, `pendulum`).
    pub name: String,
    /// Bounds of the observation vector.
    pub observation: BoxSpace,
    /// Bounds of the action vector; actions outside are clipped by the environment.
    pub action: BoxSpace,
    /// Steps after which an episode is truncated (a time limit, not a terminal state).
    pub max_episode_steps: u32,
}

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// The goal was reached (terminal).
    Success,
    /// The time limit was hit (truncation).
    Timeout,
    /// The robot hit an obstacle (terminal).
    Collision,
    /// The robot fell (terminal).
    Fall,
    /// The simulation blew up numerically (a non-finite or runaway state; terminal): the
    /// physics failed, not the walk, so it is not counted as a fall.
    BlowUp,
}

impl Outcome {
    /// Every outcome, in the order the evaluation tables list them.
    pub const ALL: [Outcome; 5] = [
        Outcome::Success,
        Outcome::Timeout,
        Outcome::Fall,
        Outcome::Collision,
        Outcome::BlowUp,
    ];

    /// The lowercase name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::Timeout => "timeout",
            Outcome::Collision => "collision",
            Outcome::Fall => "fall",
            Outcome::BlowUp => "blow-up",
        }
    }
}

/// The result of one step, besides the observation the environment wrote.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// The reward for this step.
    pub reward: f32,
    /// The episode reached a terminal state (success, collision, fall): no bootstrapping.
    pub terminated: bool,
    /// The episode was cut by the time limit: the next state's value should be bootstrapped.
    pub truncated: bool,
    /// How the episode ended, if it did.
    pub outcome: Option<Outcome>,
}

impl Transition {
    /// The episode is over, by termination or truncation.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }

    /// A transition with the flags derived from `outcome`.
    pub fn new(reward: f32, outcome: Option<Outcome>) -> Self {
        Transition {
            reward,
            terminated: matches!(
                outcome,
                Some(Outcome::Success | Outcome::Collision | Outcome::Fall | Outcome::BlowUp)
            ),
            truncated: outcome == Some(Outcome::Timeout),
            outcome,
        }
    }
}

/// Misuse of an environment, reported instead of a panic.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EnvError {
    /// The action vector has the wrong length.
    #[error("the action has {got} values but the {env} action space has {expected}")]
    ActionLength {
        /// Environment name.
        env: String,
        /// Dimensions of the action space.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// An action component is NaN or infinite.
    #[error("action[{index}] is {value}: actions must be finite numbers")]
    NonFiniteAction {
        /// Index of the offending component.
        index: usize,
        /// Its value.
        value: f32,
    },
    /// The observation buffer has the wrong length.
    #[error("the observation buffer holds {got} values but the {env} observation has {expected}")]
    ObservationLength {
        /// Environment name.
        env: String,
        /// Dimensions of the observation space.
        expected: usize,
        /// Length of the buffer given.
        got: usize,
    },
    /// A `VecEnv` was built from an empty list.
    #[error("a VecEnv needs at least one environment")]
    NoEnvironments,
    /// An environment's options are invalid.
    #[error("invalid environment configuration: {0}")]
    Config(String),
    /// The robot simulation failed (a physics or walking-engine error).
    #[error("simulation failed: {0}")]
    Simulation(String),
    /// `step` was called after the episode ended.
    #[error("the episode has ended: call reset before stepping again")]
    EpisodeOver,
    /// A saved state cannot be restored into this environment.
    #[error("cannot restore the {env} state: {message}")]
    State {
        /// Environment name.
        env: String,
        /// What does not fit.
        message: String,
    },
}

/// A reinforcement-learning environment with a gymnasium-like protocol.
///
/// Observations are written into caller-owned buffers so that vectorised stepping allocates
/// nothing. `Send` so that a [`crate::VecEnv`] can step many environments on rayon threads.
pub trait Env: Send {
    /// The spaces and episode length.
    fn spec(&self) -> &EnvSpec;

    /// Starts a new episode and writes its first observation. `Some(seed)` reseeds the
    /// environment's random generator first; `None` continues its stream.
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError>;

    /// Applies `action` (clipped to the action space), writes the next observation and
    /// returns the reward and whether (and how) the episode ended.
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<Transition, EnvError>;

    /// Everything the environment's future depends on (mid-episode state and generator), for
    /// checkpoints that resume bit for bit; `None` if the environment cannot save its state.
    fn save_state(&self) -> Option<serde_json::Value> {
        None
    }

    /// Restores a state from [`Env::save_state`] of an environment with the same options.
    fn load_state(&mut self, _state: serde_json::Value) -> Result<(), EnvError> {
        Err(EnvError::State {
            env: self.spec().name.clone(),
            message: "this environment does not save its state".into(),
        })
    }
}

/// Checks an action's length and finiteness against a spec: the shared first line of `step`.
pub fn check_action(spec: &EnvSpec, action: &[f32]) -> Result<(), EnvError> {
    if action.len() != spec.action.dim() {
        return Err(EnvError::ActionLength {
            env: spec.name.clone(),
            expected: spec.action.dim(),
            got: action.len(),
        });
    }
    match action.iter().position(|a| !a.is_finite()) {
        Some(index) => Err(EnvError::NonFiniteAction {
            index,
            value: action[index],
        }),
        None => Ok(()),
    }
}

/// Checks an observation buffer's length against a spec.
pub fn check_observation(spec: &EnvSpec, obs: &[f32]) -> Result<(), EnvError> {
    if obs.len() == spec.observation.dim() {
        Ok(())
    } else {
        Err(EnvError::ObservationLength {
            env: spec.name.clone(),
            expected: spec.observation.dim(),
            got: obs.len(),
        })
    }
}

/// Serialises an environment's state for [`Env::save_state`].
pub fn state_to_json(state: &impl serde::Serialize) -> Option<serde_json::Value> {
    serde_json::to_value(state).ok()
}

/// The leaves in which two serialisable values (options, typically) differ, each as
/// `path: saved …, this …` with `path` like `task.noise`; empty if they serialise alike.
pub fn differences(saved: &impl serde::Serialize, this: &impl serde::Serialize) -> Vec<String> {
    fn walk(path: String, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
        use serde_json::Value::Object;
        match (a, b) {
            (Object(x), Object(y)) => {
                let keys: std::collections::BTreeSet<_> = x.keys().chain(y.keys()).collect();
                let null = serde_json::Value::Null;
                for k in keys {
                    let sub = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    walk(
                        sub,
                        x.get(k).unwrap_or(&null),
                        y.get(k).unwrap_or(&null),
                        out,
                    );
                }
            }
            _ if a != b => out.push(format!("{path}: saved {a}, this {b}")),
            _ => {}
        }
    }
    let mut out = Vec::new();
    match (serde_json::to_value(saved), serde_json::to_value(this)) {
        (Ok(a), Ok(b)) => walk(String::new(), &a, &b, &mut out),
        _ => out.push("(options that cannot be compared)".into()),
    }
    out
}

/// Reads a state written by [`state_to_json`] for [`Env::load_state`], naming the
/// environment if it does not fit.
pub fn state_from_json<T: serde::de::DeserializeOwned>(
    spec: &EnvSpec,
    state: serde_json::Value,
) -> Result<T, EnvError> {
    serde_json::from_value(state).map_err(|e| EnvError::State {
        env: spec.name.clone(),
        message: e.to_string(),
    })
}
