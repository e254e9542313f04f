//! Reading Optuna's tables into [`Replay`] records. Finished trials never change (Optuna's rule),
//! so a [`TrialCache`] keeps them and each read fetches the details of the other trials only.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

use serde_json::{Map, Value};

use super::db::{Db, DbResult, SqlValue};
use super::names;
use crate::distributions::Distribution;
use crate::frozen::{Direction, FrozenTrial};
use crate::storage::replay::{Replay, StudyRecord};

/// The finished trials read so far, by trial id, with their study's id.
#[derive(Debug, Default)]
pub(super) struct TrialCache {
    finished: HashMap<usize, (usize, Arc<FrozenTrial>)>,
}

fn id(v: &SqlValue, what: &str) -> DbResult<usize> {
    v.int()
        .and_then(|i| usize::try_from(i).ok())
        .ok_or_else(|| format!("{what} is {v:?}, not an id"))
}

fn text<'a>(v: &'a SqlValue, what: &str) -> DbResult<&'a str> {
    v.text().ok_or_else(|| format!("{what} is {v:?}, not text"))
}

fn json(v: &SqlValue, what: &str) -> DbResult<Value> {
    let t = text(v, what)?;
    serde_json::from_str(t).map_err(|e| format!("{what} `{t}` is not JSON: {e}"))
}

/// The whole state of the database, reusing the cache's finished trials.
pub(super) fn load(db: &mut Db, cache: &mut TrialCache) -> DbResult<Replay> {
    let mut studies = load_studies(db)?;
    let rows = db.query(
        "SELECT trial_id, number, study_id, state, datetime_start, datetime_complete \
         FROM trials ORDER BY trial_id",
        &[],
    )?;
    let mut trials = Vec::with_capacity(rows.len());
    let mut missing = Vec::new();
    for row in &rows {
        let trial_id = id(&row[0], "trials.trial_id")?;
        let study_id = id(&row[2], "trials.study_id")?;
        let state = names::trial_state(text(&row[3], "trials.state")?)?;
        let number = id(&row[1], "trials.number")?;
        // A cached trial must still be the same row: SQLite may reuse the ids of a deleted
        // study's trials.
        match cache.finished.get(&trial_id) {
            Some((s, t)) if *s == study_id && t.number == number && t.state == state => {
                trials.push((study_id, Arc::clone(t)))
            }
            _ => {
                cache.finished.remove(&trial_id);
                let mut t = FrozenTrial::new(trial_id, number, state);
                t.datetime_start = row[4].text().map(names::from_db_time);
                t.datetime_complete = row[5].text().map(names::from_db_time);
                missing.push(trial_id);
                trials.push((study_id, Arc::new(t)));
            }
        }
    }
    if !missing.is_empty() {
        let filter = if missing.len() == rows.len() {
            String::new()
        } else {
            let list: Vec<String> = missing.iter().map(usize::to_string).collect();
            format!(" WHERE trial_id IN ({})", list.join(","))
        };
        let mut details: BTreeMap<usize, FrozenTrial> = trials
            .iter()
            .filter(|(_, t)| !cache.finished.contains_key(&t.trial_id))
            .map(|(_, t)| (t.trial_id, (**t).clone()))
            .collect();
        load_details(db, &filter, &mut details)?;
        for (study_id, t) in &mut trials {
            if let Some(full) = details.remove(&t.trial_id) {
                let full = Arc::new(full);
                if full.state.is_finished() {
                    cache
                        .finished
                        .insert(full.trial_id, (*study_id, Arc::clone(&full)));
                }
                *t = full;
            }
        }
    }
    // A deleted study's trials are gone from the table; forget them.
    if cache.finished.len() > trials.len() {
        let live: std::collections::HashSet<usize> =
            trials.iter().map(|(_, t)| t.trial_id).collect();
        cache.finished.retain(|k, _| live.contains(k));
    }
    let mut by_study: BTreeMap<usize, Vec<(usize, usize)>> = BTreeMap::new();
    for (study_id, t) in &trials {
        by_study
            .entry(*study_id)
            .or_default()
            .push((t.number, t.trial_id));
    }
    for s in studies.values_mut() {
        let mut ids = by_study.remove(&s.study_id).unwrap_or_default();
        ids.sort_unstable();
        s.trial_ids = ids.into_iter().map(|(_, id)| id).collect();
    }
    Ok(Replay::from_records(
        studies.into_values().collect(),
        trials,
    ))
}

fn load_studies(db: &mut Db) -> DbResult<BTreeMap<usize, StudyRecord>> {
    let mut studies = BTreeMap::new();
    for row in db.query("SELECT study_id, study_name FROM studies", &[])? {
        let study_id = id(&row[0], "studies.study_id")?;
        studies.insert(
            study_id,
            StudyRecord {
                study_id,
                name: text(&row[1], "studies.study_name")?.to_owned(),
                directions: Vec::new(),
                user_attrs: Map::new(),
                system_attrs: Map::new(),
                trial_ids: Vec::new(),
            },
        );
    }
    let mut directions: BTreeMap<usize, Vec<(i64, Direction)>> = BTreeMap::new();
    let rows = db.query(
        "SELECT study_id, objective, direction FROM study_directions",
        &[],
    )?;
    for row in rows {
        let objective = row[1].int().unwrap_or(0);
        let d = names::direction(text(&row[2], "study_directions.direction")?)?;
        directions
            .entry(id(&row[0], "study_directions.study_id")?)
            .or_default()
            .push((objective, d));
    }
    for (study_id, mut ds) in directions {
        if let Some(s) = studies.get_mut(&study_id) {
            ds.sort_by_key(|(objective, _)| *objective);
            s.directions = ds.into_iter().map(|(_, d)| d).collect();
        }
    }
    for (table, system) in [
        ("study_user_attributes", false),
        ("study_system_attributes", true),
    ] {
        let sql = format!("SELECT study_id, key, value_json FROM {table}");
        for row in db.query(&sql, &[])? {
            if let Some(s) = studies.get_mut(&id(&row[0], table)?) {
                let attrs = if system {
                    &mut s.system_attrs
                } else {
                    &mut s.user_attrs
                };
                attrs.insert(text(&row[1], table)?.to_owned(), json(&row[2], table)?);
            }
        }
    }
    Ok(studies)
}

/// Fills in parameters, values, intermediate values and attributes of the trials in `trials`
/// from the rows `filter` (a `WHERE` clause, or nothing for all) selects.
fn load_details(
    db: &mut Db,
    filter: &str,
    trials: &mut BTreeMap<usize, FrozenTrial>,
) -> DbResult<()> {
    let sql = format!(
        "SELECT trial_id, param_name, param_value, distribution_json FROM trial_params{filter}"
    );
    for row in db.query(&sql, &[])? {
        let Some(t) = trials.get_mut(&id(&row[0], "trial_params.trial_id")?) else {
            continue;
        };
        let name = text(&row[1], "trial_params.param_name")?.to_owned();
        let dist_json = text(&row[3], "trial_params.distribution_json")?;
        let d = Distribution::from_optuna_json(dist_json)
            .map_err(|e| format!("parameter `{name}`: {e}"))?;
        let value = row[2]
            .real()
            .ok_or_else(|| format!("parameter `{name}` has no value"))?;
        t.params.insert(name.clone(), value);
        t.distributions.insert(name, d);
    }
    let sql = format!("SELECT trial_id, objective, value, value_type FROM trial_values{filter}");
    let mut values: BTreeMap<usize, Vec<(i64, f64)>> = BTreeMap::new();
    for row in db.query(&sql, &[])? {
        let v = names::stored_value(row[2].real(), text(&row[3], "trial_values.value_type")?)?;
        values
            .entry(id(&row[0], "trial_values.trial_id")?)
            .or_default()
            .push((row[1].int().unwrap_or(0), v));
    }
    for (trial_id, mut vs) in values {
        if let Some(t) = trials.get_mut(&trial_id) {
            vs.sort_by_key(|(objective, _)| *objective);
            t.values = Some(vs.into_iter().map(|(_, v)| v).collect());
        }
    }
    let sql = format!(
        "SELECT trial_id, step, intermediate_value, intermediate_value_type \
         FROM trial_intermediate_values{filter}"
    );
    for row in db.query(&sql, &[])? {
        if let Some(t) = trials.get_mut(&id(&row[0], "trial_intermediate_values.trial_id")?) {
            let kind = text(&row[3], "trial_intermediate_values.intermediate_value_type")?;
            let v = names::stored_value(row[2].real(), kind)?;
            t.intermediate_values.insert(row[1].int().unwrap_or(0), v);
        }
    }
    for (table, system) in [
        ("trial_user_attributes", false),
        ("trial_system_attributes", true),
    ] {
        let sql = format!("SELECT trial_id, key, value_json FROM {table}{filter}");
        for row in db.query(&sql, &[])? {
            if let Some(t) = trials.get_mut(&id(&row[0], table)?) {
                let attrs = if system {
                    &mut t.system_attrs
                } else {
                    &mut t.user_attrs
                };
                attrs.insert(text(&row[1], table)?.to_owned(), json(&row[2], table)?);
            }
        }
    }
    Ok(())
}

/// Seconds since the last heartbeat of each running trial of `study_id` that has one, by
/// the database's clock (so workers' clocks need not agree).
pub(super) fn heartbeat_silences(db: &mut Db, study_id: usize) -> DbResult<BTreeMap<usize, f64>> {
    let now = names::now_sql(db.dialect());
    let sql = format!(
        "SELECT h.trial_id, h.heartbeat, {now} FROM trial_heartbeats h \
         JOIN trials t ON t.trial_id = h.trial_id \
         WHERE t.study_id = ? AND t.state = 'RUNNING'"
    );
    let mut out = BTreeMap::new();
    for row in db.query(&sql, &[study_id.into()])? {
        let (Some(beat), Some(now)) = (row[1].text(), row[2].text()) else {
            continue;
        };
        if let (Some(beat), Some(now)) = (names::parse_db_time(beat), names::parse_db_time(now)) {
            let silent = (now - beat).num_microseconds().unwrap_or(i64::MAX) as f64 * 1e-6;
            out.insert(id(&row[0], "trial_heartbeats.trial_id")?, silent);
        }
    }
    Ok(out)
}
