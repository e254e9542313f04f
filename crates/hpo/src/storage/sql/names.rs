//! How Optuna's tables spell what the library holds: enum labels of states, directions and
//! value kinds, infinite and NaN values, and times (naive UTC, as Optuna 5 stores them).

use chrono::{DateTime, NaiveDateTime, Utc};

use super::db::{DbResult, Dialect, TIME_FORMAT};
use crate::frozen::{Direction, TrialState};

/// The state of a `trials.state` label.
pub(super) fn trial_state(label: &str) -> DbResult<TrialState> {
    [
        TrialState::Running,
        TrialState::Complete,
        TrialState::Pruned,
        TrialState::Fail,
        TrialState::Waiting,
    ]
    .into_iter()
    .find(|s| s.name() == label)
    .ok_or_else(|| format!("unknown trial state `{label}`"))
}

/// The `study_directions.direction` label of a direction.
pub(super) fn direction_name(d: Direction) -> &'static str {
    match d {
        Direction::Minimize => "MINIMIZE",
        Direction::Maximize => "MAXIMIZE",
    }
}

/// The direction of a `study_directions.direction` label.
pub(super) fn direction(label: &str) -> DbResult<Direction> {
    match label {
        "MINIMIZE" => Ok(Direction::Minimize),
        "MAXIMIZE" => Ok(Direction::Maximize),
        other => Err(format!(
            "study direction `{other}` is not MINIMIZE or MAXIMIZE"
        )),
    }
}

/// A value as Optuna stores it: the float for a finite one (`FINITE`), else `NULL` and the
/// kind (`INF_POS`, `INF_NEG`, and for intermediate values `NAN`).
pub(super) fn to_stored(v: f64) -> (Option<f64>, &'static str) {
    if v.is_finite() {
        (Some(v), "FINITE")
    } else if v.is_nan() {
        (None, "NAN")
    } else if v > 0.0 {
        (None, "INF_POS")
    } else {
        (None, "INF_NEG")
    }
}

/// The value of a stored float and its kind.
pub(super) fn stored_value(v: Option<f64>, kind: &str) -> DbResult<f64> {
    match kind {
        "FINITE" => v.ok_or_else(|| "a FINITE value is NULL".to_owned()),
        "INF_POS" => Ok(f64::INFINITY),
        "INF_NEG" => Ok(f64::NEG_INFINITY),
        "NAN" => Ok(f64::NAN),
        other => Err(format!("unknown value type `{other}`")),
    }
}

/// SQL for the database's current time in the form its `DATETIME`/`TIMESTAMP` columns hold
/// (what Optuna's `func.now()` stores there).
pub(super) fn now_sql(dialect: Dialect) -> &'static str {
    match dialect {
        Dialect::Sqlite => "CURRENT_TIMESTAMP",
        Dialect::Postgres => "LOCALTIMESTAMP",
    }
}

/// A time read from a datetime column (fractional seconds optional).
pub(super) fn parse_db_time(text: &str) -> Option<NaiveDateTime> {
    NaiveDateTime::parse_from_str(text, "%Y-%m-%d %H:%M:%S%.f")
        .or_else(|_| NaiveDateTime::parse_from_str(text, "%Y-%m-%dT%H:%M:%S%.f"))
        .ok()
}

/// A datetime column's naive UTC time as the library's ISO 8601 text (what
/// [`crate::storage`] writes to journals); text that is no time is kept as it is.
pub(super) fn from_db_time(text: &str) -> String {
    match parse_db_time(text) {
        Some(t) => t.format("%Y-%m-%dT%H:%M:%S%.6f+00:00").to_string(),
        None => text.to_owned(),
    }
}

/// The library's ISO 8601 time as a datetime column holds it (naive UTC); `None` for text
/// that is no time. A time without offset is taken to be UTC already.
pub(super) fn to_db_time(iso: &str) -> Option<String> {
    let utc = match DateTime::parse_from_rfc3339(iso) {
        Ok(t) => t.with_timezone(&Utc).naive_utc(),
        Err(_) => parse_db_time(iso)?,
    };
    Some(utc.format(TIME_FORMAT).to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_and_times_round_trip_through_their_stored_forms() {
        for v in [1.5, -0.0, f64::INFINITY, f64::NEG_INFINITY] {
            let (x, kind) = to_stored(v);
            assert_eq!(stored_value(x, kind).unwrap(), v);
        }
        let (x, kind) = to_stored(f64::NAN);
        assert!(stored_value(x, kind).unwrap().is_nan());
        assert!(stored_value(None, "FINITE").is_err());
        let iso = "2026-12-20T12:34:56.123456+00:00";
        let stored = to_db_time(iso).unwrap();
        assert_eq!(stored, "2026-12-20 12:34:56.123456");
        assert_eq!(from_db_time(&stored), iso);
        assert_eq!(
            to_db_time("2026-12-20T13:34:56.5+01:00").unwrap(),
            "2026-12-20 12:34:56.500000"
        );
        assert!(parse_db_time("2026-12-20 12:34:56").is_some());
        assert_eq!(to_db_time("yesterday"), None);
        assert_eq!(trial_state("PRUNED").unwrap(), TrialState::Pruned);
        assert!(trial_state("DONE").is_err());
    }
}
