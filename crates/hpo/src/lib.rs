//! Native, Optuna-like hyperparameter search; it knows nothing of what it tunes.
//!
//! A [`Study`] optimises one objective. It hands the objective [`Trial`]s, which *suggest*
//! parameter values from [`distributions`], *report* intermediate values and ask whether to
//! *prune*. A study is composed of three replaceable parts, as in Optuna:
//! - a [`sampler`] ([`RandomSampler`], or [`TpeSampler`] with Optuna's TPE algorithm and
//!   defaults, including the multivariate and constant-liar variants),
//! - a [`pruner`] ([`MedianPruner`] with Optuna's rule, or [`NopPruner`]),
//! - a [`storage`] ([`InMemoryStorage`], or [`JournalStorage`]: an append-only file in Optuna's
//!   JournalStorage format, shared by processes and read by Optuna's own tools).
//!
//! [`Study::optimize`] runs trials on threads; failures and panics of the objective fail their
//! trial only. [`test_functions`] holds standard objectives for checking samplers.

#![warn(missing_docs)]

pub mod distributions;
pub mod error;
pub mod frozen;
pub mod pruner;
pub mod sampler;
pub mod storage;
pub mod study;
pub mod test_functions;
pub mod trial;

pub use distributions::{Choice, Distribution, ParamValue};
pub use error::{Error, Result};
pub use frozen::{Direction, FrozenTrial, TrialState};
pub use pruner::{MedianPruner, NopPruner, Pruner};
pub use sampler::{RandomSampler, Sampler, TpeOptions, TpeSampler};
pub use storage::{InMemoryStorage, JournalStorage, Storage};
pub use study::{Study, StudyBuilder};
pub use trial::{Trial, TrialError};
