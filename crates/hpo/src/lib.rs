//! Native, Optuna-like hyperparameter search (spec §6, thesis §5.6: the thesis tuned PPO with
//! Optuna's TPE); it knows nothing of what it tunes.
//!
//! ```text
//!   ppo::search, baseline::search, cli ──► hpo (depends on no crate of ours)
//!
//!   Study ──ask──► Trial ──suggest──► Sampler (TPE, random) ──reads──► Storage (memory,
//!     ▲              └──report──► Pruner (median)                          ▲     journal, SQL)
//!     └──────────────── tell (value, state) ───────────────────────────────┘
//! ```
//!
//! A [`Study`] optimises one objective. It hands the objective [`Trial`]s, which *suggest*
//! parameter values from [`distributions`], *report* intermediate values and ask whether to
//! *prune*. A study is composed of three replaceable parts, as in Optuna:
//! - a [`sampler`] ([`RandomSampler`], or [`TpeSampler`] with Optuna's TPE algorithm and
//!   defaults, including the multivariate and constant-liar variants),
//! - a [`pruner`] ([`MedianPruner`] with Optuna's rule, or [`NopPruner`]),
//! - a [`storage`] ([`InMemoryStorage`]; [`JournalStorage`], an append-only file in Optuna's
//!   JournalStorage format, shared by processes; or [`SqlStorage`], a SQLite file or a
//!   PostgreSQL server in Optuna's RDB schema, shared by processes on many hosts). Optuna's
//!   own tools (`optuna-dashboard`, `RDBStorage`) read and write both shared storages.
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
//!
//! # Where it differs from Optuna 5.1
//! The samplers, the pruner and both shared storage formats follow Optuna 5.1 (its defaults
//! included: TPE multivariate with the constant liar); a study written here loads in Optuna and
//! the other way round. What differs:
//! - one objective per study (no multi-objective samplers or Pareto fronts);
//! - a seeded sampler draws by default from a generator per trial and decision
//!   ([`RandomStream::PerTrial`]), so that parallel trials cannot change each other's draws;
//!   [`RandomStream::Numpy`] draws from NumPy's `RandomState(seed)` in Optuna's order instead,
//!   and a sequential study then chooses Optuna's trials for the same seed (where observations
//!   of a discrete parameter are equal, those of NumPy's stable sort: its default sort orders
//!   them differently on different CPUs);
//! - a running trial records its worker (`hpo:worker`, host and pid) as a system attribute, so a
//!   worker on the same machine fails the trials of a dead process at once, heartbeats or not;
//! - in a journal, heartbeats are the trial's system attribute `hpo:heartbeat` (Unix seconds by
//!   the worker's clock); in an SQL storage they are Optuna's `trial_heartbeats` rows, by the
//!   database's clock, as Optuna writes them;
//! - an SQL storage lets one worker write at a time (SQLite's write lock; a PostgreSQL advisory
//!   lock) where Optuna locks rows: a trial is created and numbered in one transaction either
//!   way, and writes are short, so this costs nothing at the rates a training search writes;
//! - SQLite and PostgreSQL only (no MySQL), and no schema migration: a database at another
//!   schema revision than Optuna 3.2–5.1's `v3.2.0.a` is refused with the command that upgrades it.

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
pub use sampler::{RandomSampler, RandomStream, Sampler, TpeOptions, TpeSampler};
pub use space::{Param, Range, Value};
pub use storage::{InMemoryStorage, JournalStorage, SqlStorage, Storage};
pub use study::{Heartbeat, Study, StudyBuilder};
pub use trial::{Trial, TrialError};
