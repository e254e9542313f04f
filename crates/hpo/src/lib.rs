//! Native, Optuna-like hyperparameter search (spec §6, thesis §5.6: the thesis tuned PPO with
//! Optuna's TPE); it knows nothing of what it tunes.
//!
//! ```text
//!   ppo::search, baseline::search, cli ──► hpo (depends on no crate of ours)
//!
//!   Study ──ask──► Trial ──suggest──► Sampler (TPE, random) ──reads──► Storage (memory, journal)
//!     ▲              └──report──► Pruner (median)                          ▲
//!     └──────────────── tell (value, state) ───────────────────────────────┘
//! ```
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
//! trial only. [`test_functions`] holds standard objectives for checking samplers, and
//! [`bench`] measures a sampler on them (`cli bench tpe`).
//!
//! ```
//! use hpo::{Direction, JournalStorage, MedianPruner, Study, TpeSampler, TrialError, TrialState};
//! # let dir = tempfile::tempdir().unwrap();
//! # let path = dir.path().join("study.log");
//! let study = Study::builder()
//!     .name("demo")
//!     .direction(Direction::Minimize)
//!     .storage(JournalStorage::open(&path)?) // resumable, shareable, Optuna-readable
//!     .sampler(TpeSampler::seeded(1))
//!     .pruner(MedianPruner::default())
//!     .load_if_exists(true)
//!     .build()?;
//! let progress = |s: &Study, t: &hpo::FrozenTrial| {
//!     let pruned = s.trials().map_or(0, |ts| ts.iter().filter(|t| t.state == TrialState::Pruned).count());
//!     eprintln!("trial {} {:?}, best {:?}, pruned {pruned}", t.number, t.state, s.best_value());
//! };
//! study.optimize_with_callback(
//!     |t| {
//!         let x = t.suggest_float("x", -5.0, 5.0)?;
//!         let lr = t.suggest_float_log("lr", 1e-5, 1e-1)?;
//!         for step in 0..3 {
//!             t.report(x * x + step as f64, step)?;
//!             if t.should_prune()? {
//!                 return Err(TrialError::Pruned);
//!             }
//!         }
//!         Ok(x * x + (lr.log10() + 3.0).powi(2))
//!     },
//!     40,
//!     1,
//!     &progress,
//! )?;
//! assert_eq!(study.trials()?.len(), 40);
//! assert!(study.best_value()?.unwrap() < 1.0);
//! # Ok::<(), hpo::Error>(())
//! ```

#![warn(missing_docs)]

pub mod bench;
pub mod distributions;
pub mod error;
pub mod frozen;
pub mod pruner;
pub mod report;
pub mod sampler;
pub mod space;
pub mod storage;
pub mod study;
pub mod test_functions;
pub mod trial;

pub use distributions::{Choice, Distribution, ParamValue};
pub use error::{Error, Result};
pub use frozen::{Direction, FrozenTrial, TrialState};
pub use pruner::{MedianPruner, NopPruner, Pruner};
pub use sampler::{RandomSampler, Sampler, TpeOptions, TpeSampler};
pub use space::{Param, Range, Value};
pub use storage::{InMemoryStorage, JournalStorage, Storage};
pub use study::{Heartbeat, Study, StudyBuilder};
pub use trial::{Trial, TrialError};
