//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in a study, its storage or its samplers.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A distribution was asked for with bounds or options that cannot work together.
    #[error("parameter `{param}`: invalid distribution: {reason}")]
    InvalidDistribution {
        /// The parameter's name.
        param: String,
        /// What is wrong, with the offending values.
        reason: String,
    },
    /// A parameter was suggested with a distribution of another kind than before in the study.
    #[error(
        "parameter `{param}`: distribution {new} is incompatible with {old} used earlier in the study"
    )]
    IncompatibleDistribution {
        /// The parameter's name.
        param: String,
        /// The distribution used before, as Optuna's JSON.
        old: String,
        /// The distribution asked for now, as Optuna's JSON.
        new: String,
    },
    /// A value (a fixed or enqueued parameter, a reported value) is not allowed.
    #[error("invalid value: {0}")]
    InvalidValue(String),
    /// A journal file could not be read or written.
    #[error("journal {path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// An SQL database could not be opened, read or written, or does not hold Optuna's schema.
    #[error("database {url}: {reason}")]
    Database {
        /// The database's address, without its password.
        url: String,
        /// What went wrong.
        reason: String,
    },
    /// A line of a journal file is not a valid JournalStorage operation.
    #[error("journal {path}, line {line}: {reason}")]
    MalformedJournal {
        /// The journal file.
        path: PathBuf,
        /// The 1-based line number.
        line: usize,
        /// What is wrong with the line.
        reason: String,
    },
    /// A study with this name exists already (and loading it was not asked for).
    #[error("a study named `{0}` exists already in the storage")]
    StudyExists(String),
    /// No study with this name or id exists in the storage.
    #[error("no study `{0}` in the storage")]
    StudyNotFound(String),
    /// A study exists under the name but with another optimisation direction.
    #[error("study `{name}` is stored with direction {stored:?}, but {requested:?} was asked for")]
    DirectionMismatch {
        /// The study's name.
        name: String,
        /// The direction in the storage.
        stored: crate::Direction,
        /// The direction asked for.
        requested: crate::Direction,
    },
    /// No trial with this id exists in the storage.
    #[error("no trial with id {0} in the storage")]
    TrialNotFound(usize),
    /// A trial was not created because the study holds its limit of trials already.
    #[error("the study holds {0} trials already, its limit")]
    TrialLimit(usize),
    /// The trial is finished and cannot be changed any more.
    #[error("trial {0} has already finished and cannot be updated")]
    TrialFinished(usize),
    /// A CSV export failed.
    #[error("CSV export: {0}")]
    Csv(#[from] csv::Error),
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
