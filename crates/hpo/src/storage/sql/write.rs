//! Writing one [`JournalOp`] as rows of Optuna's tables, with Optuna's RDB semantics: ids from
//! the database, a trial's number the count of its study's earlier trials, attributes and
//! values replaced in place, a deleted study's rows removed with it.

use serde_json::Value;

use super::db::{Db, DbResult, SqlValue};
use super::names;
use crate::frozen::TrialState;
use crate::storage::replay::{Committed, JournalOp, TrialTemplate};

/// Writes `op`, which the current state has accepted, inside the caller's exclusive
/// transaction.
pub(super) fn write(db: &mut Db, op: &JournalOp) -> DbResult<Committed> {
    Ok(match op {
        JournalOp::CreateStudy { name, directions } => {
            let rows = db.query(
                "INSERT INTO studies (study_name) VALUES (?) RETURNING study_id",
                &[name.as_str().into()],
            )?;
            let study_id = returned_id(&rows)?;
            for (objective, d) in directions.iter().enumerate() {
                db.execute(
                    "INSERT INTO study_directions (direction, study_id, objective) \
                     VALUES (?, ?, ?)",
                    &[
                        names::direction_name(*d).into(),
                        study_id.into(),
                        objective.into(),
                    ],
                )?;
            }
            Committed::Study(study_id)
        }
        JournalOp::DeleteStudy { study_id } => {
            delete_study(db, *study_id)?;
            Committed::Updated
        }
        JournalOp::SetStudyUserAttr { .. }
        | JournalOp::SetStudySystemAttr { .. }
        | JournalOp::SetTrialUserAttr { .. }
        | JournalOp::SetTrialSystemAttr { .. } => {
            let (table, column, id, key, value) = attribute(op).expect("an attribute operation");
            set_attr(db, table, column, id, key, value)?;
            Committed::Updated
        }
        JournalOp::CreateTrial {
            study_id,
            datetime_start,
            template,
            ..
        } => Committed::Trial(create_trial(
            db,
            *study_id,
            datetime_start.as_deref(),
            template.as_deref(),
        )?),
        JournalOp::SetParam {
            trial_id,
            name,
            internal,
            distribution,
        } => {
            let json = distribution.to_optuna_json();
            upsert(
                db,
                "UPDATE trial_params SET param_value = ?, distribution_json = ? \
                 WHERE trial_id = ? AND param_name = ?",
                "INSERT INTO trial_params (param_value, distribution_json, trial_id, param_name) \
                 VALUES (?, ?, ?, ?)",
                &[
                    (*internal).into(),
                    json.into(),
                    (*trial_id).into(),
                    name.as_str().into(),
                ],
            )?;
            Committed::Updated
        }
        JournalOp::SetState {
            trial_id,
            state,
            values,
            datetime,
        } => {
            set_state(
                db,
                *trial_id,
                *state,
                values.as_deref(),
                datetime.as_deref(),
            )?;
            Committed::Updated
        }
        JournalOp::SetIntermediate {
            trial_id,
            step,
            value,
        } => {
            set_intermediate(db, *trial_id, *step, *value)?;
            Committed::Updated
        }
    })
}

/// Where an attribute operation writes: its table, the owner's id column and id, and the
/// key and value; `None` for the other operations.
fn attribute(op: &JournalOp) -> Option<(&'static str, &'static str, usize, &str, &Value)> {
    Some(match op {
        JournalOp::SetStudyUserAttr {
            study_id,
            key,
            value,
        } => ("study_user_attributes", "study_id", *study_id, key, value),
        JournalOp::SetStudySystemAttr {
            study_id,
            key,
            value,
        } => ("study_system_attributes", "study_id", *study_id, key, value),
        JournalOp::SetTrialUserAttr {
            trial_id,
            key,
            value,
        } => ("trial_user_attributes", "trial_id", *trial_id, key, value),
        JournalOp::SetTrialSystemAttr {
            trial_id,
            key,
            value,
        } => ("trial_system_attributes", "trial_id", *trial_id, key, value),
        _ => return None,
    })
}

/// Records the database's current time as `trial_id`'s heartbeat (Optuna's
/// `record_heartbeat`: one row per trial, updated in place).
pub(super) fn record_heartbeat(db: &mut Db, trial_id: usize) -> DbResult<()> {
    let now = names::now_sql(db.dialect());
    upsert(
        db,
        &format!("UPDATE trial_heartbeats SET heartbeat = {now} WHERE trial_id = ?"),
        &format!("INSERT INTO trial_heartbeats (heartbeat, trial_id) VALUES ({now}, ?)"),
        &[trial_id.into()],
    )
}

fn returned_id(rows: &[Vec<SqlValue>]) -> DbResult<usize> {
    rows.first()
        .and_then(|r| r.first())
        .and_then(SqlValue::int)
        .and_then(|i| usize::try_from(i).ok())
        .ok_or_else(|| "the database returned no id for the new row".to_owned())
}

/// Runs `update`; if it changed no row, runs `insert` with the same parameters (both name
/// the columns in the same order). The caller's exclusive transaction makes this atomic.
fn upsert(db: &mut Db, update: &str, insert: &str, params: &[SqlValue]) -> DbResult<()> {
    if db.execute(update, params)? == 0 {
        db.execute(insert, params)?;
    }
    Ok(())
}

fn set_attr(
    db: &mut Db,
    table: &str,
    owner: &str,
    owner_id: usize,
    key: &str,
    value: &Value,
) -> DbResult<()> {
    upsert(
        db,
        &format!("UPDATE {table} SET value_json = ? WHERE {owner} = ? AND \"key\" = ?"),
        &format!("INSERT INTO {table} (value_json, {owner}, \"key\") VALUES (?, ?, ?)"),
        &[value.to_string().into(), owner_id.into(), key.into()],
    )
}

fn set_intermediate(db: &mut Db, trial_id: usize, step: i64, value: f64) -> DbResult<()> {
    let (v, kind) = names::to_stored(value);
    upsert(
        db,
        "UPDATE trial_intermediate_values SET intermediate_value = ?, \
         intermediate_value_type = ? WHERE trial_id = ? AND step = ?",
        "INSERT INTO trial_intermediate_values \
         (intermediate_value, intermediate_value_type, trial_id, step) VALUES (?, ?, ?, ?)",
        &[v.into(), kind.into(), trial_id.into(), step.into()],
    )
}

fn set_values(db: &mut Db, trial_id: usize, values: &[f64]) -> DbResult<()> {
    for (objective, &value) in values.iter().enumerate() {
        if value.is_nan() {
            return Err("an objective value is NaN, which Optuna's schema cannot hold".into());
        }
        let (v, kind) = names::to_stored(value);
        upsert(
            db,
            "UPDATE trial_values SET value = ?, value_type = ? \
             WHERE trial_id = ? AND objective = ?",
            "INSERT INTO trial_values (value, value_type, trial_id, objective) \
             VALUES (?, ?, ?, ?)",
            &[v.into(), kind.into(), trial_id.into(), objective.into()],
        )?;
    }
    Ok(())
}

fn set_state(
    db: &mut Db,
    trial_id: usize,
    state: TrialState,
    values: Option<&[f64]>,
    datetime: Option<&str>,
) -> DbResult<()> {
    if let Some(values) = values {
        set_values(db, trial_id, values)?;
    }
    let time = datetime.and_then(names::to_db_time);
    let column = if state == TrialState::Running {
        Some("datetime_start")
    } else if state.is_finished() {
        Some("datetime_complete")
    } else {
        None
    };
    match (column, time) {
        (Some(column), Some(time)) => db.execute(
            &format!("UPDATE trials SET state = ?, {column} = ? WHERE trial_id = ?"),
            &[state.name().into(), time.into(), trial_id.into()],
        )?,
        _ => db.execute(
            "UPDATE trials SET state = ? WHERE trial_id = ?",
            &[state.name().into(), trial_id.into()],
        )?,
    };
    Ok(())
}

fn create_trial(
    db: &mut Db,
    study_id: usize,
    datetime_start: Option<&str>,
    template: Option<&TrialTemplate>,
) -> DbResult<usize> {
    // Optuna numbers a trial by the count of its study's trials with smaller ids; inside the
    // exclusive transaction, that is every trial of the study so far.
    let count = db.query(
        "SELECT COUNT(*) FROM trials WHERE study_id = ?",
        &[study_id.into()],
    )?;
    let number = count
        .first()
        .and_then(|r| r[0].int())
        .ok_or("the database did not count the study's trials")?;
    let state = template.map_or(TrialState::Running, |t| t.state);
    let complete = template.and_then(|t| t.datetime_complete.as_deref());
    let rows = db.query(
        "INSERT INTO trials (number, study_id, state, datetime_start, datetime_complete) \
         VALUES (?, ?, ?, ?, ?) RETURNING trial_id",
        &[
            number.into(),
            study_id.into(),
            state.name().into(),
            datetime_start.and_then(names::to_db_time).into(),
            complete.and_then(names::to_db_time).into(),
        ],
    )?;
    let trial_id = returned_id(&rows)?;
    let Some(t) = template else {
        return Ok(trial_id);
    };
    if let Some(values) = &t.values {
        set_values(db, trial_id, values)?;
    }
    for (name, internal) in &t.params {
        let Some(d) = t.distributions.get(name) else {
            return Err(format!(
                "parameter `{name}` of the new trial has no distribution"
            ));
        };
        db.execute(
            "INSERT INTO trial_params (trial_id, param_name, param_value, distribution_json) \
             VALUES (?, ?, ?, ?)",
            &[
                trial_id.into(),
                name.as_str().into(),
                (*internal).into(),
                d.to_optuna_json().into(),
            ],
        )?;
    }
    for (step, value) in &t.intermediate_values {
        set_intermediate(db, trial_id, *step, *value)?;
    }
    for (table, attrs) in [
        ("trial_user_attributes", &t.user_attrs),
        ("trial_system_attributes", &t.system_attrs),
    ] {
        for (key, value) in attrs {
            set_attr(db, table, "trial_id", trial_id, key, value)?;
        }
    }
    Ok(trial_id)
}

/// Removes a study and every row that belongs to it (Optuna's ORM cascades).
fn delete_study(db: &mut Db, study_id: usize) -> DbResult<()> {
    let id = [SqlValue::from(study_id)];
    for table in [
        "trial_params",
        "trial_values",
        "trial_intermediate_values",
        "trial_user_attributes",
        "trial_system_attributes",
        "trial_heartbeats",
    ] {
        db.execute(
            &format!(
                "DELETE FROM {table} WHERE trial_id IN \
                 (SELECT trial_id FROM trials WHERE study_id = ?)"
            ),
            &id,
        )?;
    }
    for table in [
        "trials",
        "study_directions",
        "study_user_attributes",
        "study_system_attributes",
        "studies",
    ] {
        db.execute(&format!("DELETE FROM {table} WHERE study_id = ?"), &id)?;
    }
    Ok(())
}
