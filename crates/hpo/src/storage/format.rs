//! JournalStorage lines: one compact JSON object per operation, `op_code` and `worker_id` first,
//! with NaN and infinities as the bare tokens `NaN`, `Infinity`, `-Infinity` that Python's
//! `json` module writes and reads.

use std::collections::BTreeMap;

use serde_json::{Map, Value, json};

use super::replay::{JournalOp, TrialTemplate};
use crate::distributions::{Distribution, py_float_repr};
use crate::frozen::{Direction, TrialState};

/// Marks a non-finite number while the line passes through `serde_json`, which has no NaN.
/// Attribute values read from Optuna keep the marker, so that rewriting them restores the token.
const NONFINITE: char = '\u{1}';

/// Replaces the bare tokens `NaN`, `Infinity` and `-Infinity` outside strings by marker strings.
fn protect_nonfinite(line: &str) -> String {
    let mut out = String::with_capacity(line.len() + 8);
    let mut in_string = false;
    let mut escaped = false;
    let mut rest = line;
    while let Some(c) = rest.chars().next() {
        if in_string {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            rest = &rest[c.len_utf8()..];
            continue;
        }
        if c == '"' {
            in_string = true;
        }
        let token = ["-Infinity", "Infinity", "NaN"]
            .into_iter()
            .find(|t| rest.starts_with(t));
        match token {
            Some(t) => {
                out.push_str("\"\\u0001");
                out.push_str(t);
                out.push('"');
                rest = &rest[t.len()..];
            }
            None => {
                out.push(c);
                rest = &rest[c.len_utf8()..];
            }
        }
    }
    out
}

/// Turns marker strings of [`protect_nonfinite`] back into bare tokens in written JSON.
fn restore_nonfinite(json: &str) -> String {
    let mut s = json.to_owned();
    for t in ["-Infinity", "Infinity", "NaN"] {
        s = s.replace(&format!("\"\\u0001{t}\""), t);
    }
    s
}

fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::String(format!("{NONFINITE}{}", py_float_repr(x)))
    }
}

fn as_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => match s.strip_prefix(NONFINITE)? {
            "NaN" => Some(f64::NAN),
            "Infinity" => Some(f64::INFINITY),
            "-Infinity" => Some(f64::NEG_INFINITY),
            _ => None,
        },
        _ => None,
    }
}

/// Encodes one operation as a journal line (without the newline) written by `worker_id`.
pub fn encode(op: &JournalOp, worker_id: &str) -> String {
    let mut fields: Vec<(&str, Value)> = Vec::new();
    let code = match op {
        JournalOp::CreateStudy { name, directions } => {
            fields.push(("study_name", json!(name)));
            let d: Vec<i64> = directions.iter().map(|d| d.code()).collect();
            fields.push(("directions", json!(d)));
            0
        }
        JournalOp::DeleteStudy { study_id } => {
            fields.push(("study_id", json!(study_id)));
            1
        }
        JournalOp::SetStudyUserAttr {
            study_id,
            key,
            value,
        } => {
            fields.push(("study_id", json!(study_id)));
            fields.push(("user_attr", json!({ key.as_str(): value })));
            2
        }
        JournalOp::SetStudySystemAttr {
            study_id,
            key,
            value,
        } => {
            fields.push(("study_id", json!(study_id)));
            fields.push(("system_attr", json!({ key.as_str(): value })));
            3
        }
        JournalOp::CreateTrial {
            study_id,
            datetime_start,
            template,
            ..
        } => {
            fields.push(("study_id", json!(study_id)));
            fields.push(("datetime_start", json!(datetime_start)));
            if let Some(t) = template {
                fields.push(("state", json!(t.state.code())));
                let single = t
                    .values
                    .as_ref()
                    .filter(|v| v.len() == 1)
                    .map(|v| num(v[0]));
                let multi = t.values.as_ref().filter(|v| v.len() > 1);
                fields.push(("value", single.unwrap_or(Value::Null)));
                fields.push((
                    "values",
                    multi.map_or(Value::Null, |v| {
                        Value::Array(v.iter().map(|&x| num(x)).collect())
                    }),
                ));
                if let Some(c) = &t.datetime_complete {
                    fields.push(("datetime_complete", json!(c)));
                }
                let dists: Map<String, Value> = t
                    .distributions
                    .iter()
                    .map(|(k, d)| (k.clone(), json!(d.to_optuna_json())))
                    .collect();
                fields.push(("distributions", Value::Object(dists)));
                let params: Map<String, Value> = t
                    .params
                    .iter()
                    .map(|(k, &v)| (k.clone(), internal_json(t.distributions.get(k), v)))
                    .collect();
                fields.push(("params", Value::Object(params)));
                fields.push(("user_attrs", Value::Object(t.user_attrs.clone())));
                fields.push(("system_attrs", Value::Object(t.system_attrs.clone())));
                let iv: Map<String, Value> = t
                    .intermediate_values
                    .iter()
                    .map(|(k, &v)| (k.to_string(), num(v)))
                    .collect();
                fields.push(("intermediate_values", Value::Object(iv)));
            }
            4
        }
        JournalOp::SetParam {
            trial_id,
            name,
            internal,
            distribution,
        } => {
            fields.push(("trial_id", json!(trial_id)));
            fields.push(("param_name", json!(name)));
            fields.push((
                "param_value_internal",
                internal_json(Some(distribution), *internal),
            ));
            fields.push(("distribution", json!(distribution.to_optuna_json())));
            5
        }
        JournalOp::SetState {
            trial_id,
            state,
            values,
            datetime,
        } => {
            fields.push(("trial_id", json!(trial_id)));
            fields.push(("state", json!(state.code())));
            fields.push((
                "values",
                values.as_ref().map_or(Value::Null, |v| {
                    Value::Array(v.iter().map(|&x| num(x)).collect())
                }),
            ));
            if *state == TrialState::Running {
                fields.push(("datetime_start", json!(datetime)));
            } else if state.is_finished() {
                fields.push(("datetime_complete", json!(datetime)));
            }
            6
        }
        JournalOp::SetIntermediate {
            trial_id,
            step,
            value,
        } => {
            fields.push(("trial_id", json!(trial_id)));
            fields.push(("step", json!(step)));
            fields.push(("intermediate_value", num(*value)));
            7
        }
        JournalOp::SetTrialUserAttr {
            trial_id,
            key,
            value,
        } => {
            fields.push(("trial_id", json!(trial_id)));
            fields.push(("user_attr", json!({ key.as_str(): value })));
            8
        }
        JournalOp::SetTrialSystemAttr {
            trial_id,
            key,
            value,
        } => {
            fields.push(("trial_id", json!(trial_id)));
            fields.push(("system_attr", json!({ key.as_str(): value })));
            9
        }
    };
    let mut line = format!("{{\"op_code\":{code},\"worker_id\":{}", json!(worker_id));
    for (k, v) in fields {
        line.push_str(&format!(",\"{k}\":{v}"));
    }
    line.push('}');
    restore_nonfinite(&line)
}

/// Categorical indices are written as integers, as Optuna does; numbers as floats.
fn internal_json(d: Option<&Distribution>, v: f64) -> Value {
    match d {
        Some(Distribution::Categorical(_)) if v.fract() == 0.0 => json!(v as i64),
        _ => num(v),
    }
}

fn field<'a>(obj: &'a Map<String, Value>, key: &str) -> Result<&'a Value, String> {
    obj.get(key).ok_or_else(|| format!("missing field `{key}`"))
}

fn usize_field(obj: &Map<String, Value>, key: &str) -> Result<usize, String> {
    field(obj, key)?
        .as_u64()
        .map(|v| v as usize)
        .ok_or_else(|| format!("field `{key}` is not a non-negative integer"))
}

fn f64_field(obj: &Map<String, Value>, key: &str) -> Result<f64, String> {
    as_f64(field(obj, key)?).ok_or_else(|| format!("field `{key}` is not a number"))
}

fn opt_str(obj: &Map<String, Value>, key: &str) -> Result<Option<String>, String> {
    match obj.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(s)) => Ok(Some(s.clone())),
        Some(_) => Err(format!("field `{key}` is not a string")),
    }
}

fn values_field(v: Option<&Value>) -> Result<Option<Vec<f64>>, String> {
    match v {
        None | Some(Value::Null) => Ok(None),
        Some(Value::Array(a)) => a
            .iter()
            .map(|x| as_f64(x).ok_or_else(|| "field `values` holds a non-number".to_owned()))
            .collect::<Result<Vec<_>, _>>()
            .map(Some),
        Some(_) => Err("field `values` is not a list".into()),
    }
}

fn state_field(obj: &Map<String, Value>) -> Result<TrialState, String> {
    let code = field(obj, "state")?
        .as_i64()
        .ok_or("field `state` is not an integer")?;
    TrialState::from_code(code).ok_or_else(|| format!("unknown trial state {code} (allowed 0-4)"))
}

fn one_attr(obj: &Map<String, Value>, key: &str) -> Result<(String, Value), String> {
    let attr = field(obj, key)?
        .as_object()
        .ok_or_else(|| format!("field `{key}` is not an object"))?;
    let mut it = attr.iter();
    match (it.next(), it.next()) {
        (Some((k, v)), None) => Ok((k.clone(), v.clone())),
        _ => Err(format!("field `{key}` must hold exactly one attribute")),
    }
}

fn attrs(obj: &Map<String, Value>, key: &str) -> Result<Map<String, Value>, String> {
    match obj.get(key) {
        None => Ok(Map::new()),
        Some(Value::Object(o)) => Ok(o.clone()),
        Some(_) => Err(format!("field `{key}` is not an object")),
    }
}

/// Whether `line` is a write cut short (by a killed writer): JSON that ends before its object
/// does. Such a line is skipped on replay; any other malformed line is an error.
pub fn is_cut(line: &str) -> bool {
    serde_json::from_str::<Value>(&protect_nonfinite(line)).is_err_and(|e| e.is_eof())
}

/// Op code 10 (`DISCARD_TRIALS`): Optuna's journal defines it for another writer and skips it
/// on replay; so do we.
const DISCARD_TRIALS: i64 = 10;

/// Decodes one journal line into its operation (`None` for one that replay skips) and worker
/// id; the error says what is wrong.
pub fn decode(line: &str) -> Result<(Option<JournalOp>, String), String> {
    let value: Value =
        serde_json::from_str(&protect_nonfinite(line)).map_err(|e| format!("not JSON: {e}"))?;
    let obj = value.as_object().ok_or("not a JSON object")?;
    let code = field(obj, "op_code")?
        .as_i64()
        .ok_or("field `op_code` is not an integer")?;
    let worker = field(obj, "worker_id")?
        .as_str()
        .ok_or("field `worker_id` is not a string")?
        .to_owned();
    let op = match code {
        DISCARD_TRIALS => return Ok((None, worker)),
        0 => {
            let name = field(obj, "study_name")?
                .as_str()
                .ok_or("field `study_name` is not a string")?
                .to_owned();
            let directions = field(obj, "directions")?
                .as_array()
                .ok_or("field `directions` is not a list")?
                .iter()
                .map(|d| {
                    d.as_i64()
                        .and_then(Direction::from_code)
                        .ok_or_else(|| format!("unknown direction {d} (allowed 1, 2)"))
                })
                .collect::<Result<Vec<_>, _>>()?;
            JournalOp::CreateStudy { name, directions }
        }
        1 => JournalOp::DeleteStudy {
            study_id: usize_field(obj, "study_id")?,
        },
        2 | 3 => {
            let study_id = usize_field(obj, "study_id")?;
            if code == 2 {
                let (key, value) = one_attr(obj, "user_attr")?;
                JournalOp::SetStudyUserAttr {
                    study_id,
                    key,
                    value,
                }
            } else {
                let (key, value) = one_attr(obj, "system_attr")?;
                JournalOp::SetStudySystemAttr {
                    study_id,
                    key,
                    value,
                }
            }
        }
        4 => {
            let study_id = usize_field(obj, "study_id")?;
            let datetime_start = opt_str(obj, "datetime_start")?;
            let template = if obj.contains_key("state") {
                let mut distributions = BTreeMap::new();
                for (k, v) in attrs(obj, "distributions")? {
                    let text = v
                        .as_str()
                        .ok_or_else(|| format!("distribution of `{k}` is not a string"))?;
                    distributions.insert(k, Distribution::from_optuna_json(text)?);
                }
                let mut params = BTreeMap::new();
                for (k, v) in obj
                    .get("params")
                    .and_then(Value::as_object)
                    .into_iter()
                    .flatten()
                {
                    let x = as_f64(v).ok_or_else(|| format!("parameter `{k}` is not a number"))?;
                    if !distributions.contains_key(k) {
                        return Err(format!("parameter `{k}` has no distribution"));
                    }
                    params.insert(k.clone(), x);
                }
                let mut intermediate_values = BTreeMap::new();
                for (k, v) in obj
                    .get("intermediate_values")
                    .and_then(Value::as_object)
                    .into_iter()
                    .flatten()
                {
                    let step: i64 = k
                        .parse()
                        .map_err(|_| format!("step `{k}` is not an integer"))?;
                    let x =
                        as_f64(v).ok_or_else(|| format!("value at step {k} is not a number"))?;
                    intermediate_values.insert(step, x);
                }
                let mut values = values_field(obj.get("values"))?;
                if values.is_none()
                    && let Some(v) = obj.get("value").filter(|v| !v.is_null())
                {
                    values = Some(vec![as_f64(v).ok_or("field `value` is not a number")?]);
                }
                Some(Box::new(TrialTemplate {
                    state: state_field(obj)?,
                    values,
                    params,
                    distributions,
                    intermediate_values,
                    user_attrs: attrs(obj, "user_attrs")?,
                    system_attrs: attrs(obj, "system_attrs")?,
                    datetime_complete: opt_str(obj, "datetime_complete")?,
                }))
            } else {
                None
            };
            JournalOp::CreateTrial {
                study_id,
                datetime_start,
                template,
                limit: None,
            }
        }
        5 => {
            let text = field(obj, "distribution")?
                .as_str()
                .ok_or("field `distribution` is not a string")?;
            JournalOp::SetParam {
                trial_id: usize_field(obj, "trial_id")?,
                name: field(obj, "param_name")?
                    .as_str()
                    .ok_or("field `param_name` is not a string")?
                    .to_owned(),
                internal: f64_field(obj, "param_value_internal")?,
                distribution: Distribution::from_optuna_json(text)?,
            }
        }
        6 => {
            let state = state_field(obj)?;
            let datetime = if state == TrialState::Running {
                opt_str(obj, "datetime_start")?
            } else {
                opt_str(obj, "datetime_complete")?
            };
            JournalOp::SetState {
                trial_id: usize_field(obj, "trial_id")?,
                state,
                values: values_field(obj.get("values"))?,
                datetime,
            }
        }
        7 => JournalOp::SetIntermediate {
            trial_id: usize_field(obj, "trial_id")?,
            step: field(obj, "step")?
                .as_i64()
                .ok_or("field `step` is not an integer")?,
            value: f64_field(obj, "intermediate_value")?,
        },
        8 | 9 => {
            let trial_id = usize_field(obj, "trial_id")?;
            if code == 8 {
                let (key, value) = one_attr(obj, "user_attr")?;
                JournalOp::SetTrialUserAttr {
                    trial_id,
                    key,
                    value,
                }
            } else {
                let (key, value) = one_attr(obj, "system_attr")?;
                JournalOp::SetTrialSystemAttr {
                    trial_id,
                    key,
                    value,
                }
            }
        }
        other => return Err(format!("unknown op_code {other} (allowed 0-10)")),
    };
    Ok((Some(op), worker))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nonfinite_tokens_survive_a_round_trip_but_strings_are_untouched() {
        let line = r#"{"op_code":7,"worker_id":"NaN-Infinity","trial_id":0,"step":1,"intermediate_value":-Infinity}"#;
        let (op, worker) = decode(line).unwrap();
        let op = op.unwrap();
        assert_eq!(worker, "NaN-Infinity");
        let JournalOp::SetIntermediate { value, .. } = op else {
            panic!("{op:?}")
        };
        assert_eq!(value, f64::NEG_INFINITY);
        assert_eq!(encode(&op, &worker), line);
        let nan = r#"{"op_code":6,"worker_id":"w","trial_id":2,"state":1,"values":[NaN],"datetime_complete":"t"}"#;
        let (op, _) = decode(nan).unwrap();
        assert_eq!(encode(&op.unwrap(), "w"), nan);
    }

    #[test]
    fn discard_trials_lines_are_skipped_as_optuna_does() {
        let line = r#"{"op_code":10,"worker_id":"w","study_id":0,"trial_ids":[1,2]}"#;
        assert_eq!(decode(line).unwrap(), (None, "w".to_string()));
    }

    #[test]
    fn decode_names_what_is_wrong() {
        assert!(
            decode("{\"op_code\":12,\"worker_id\":\"w\"}")
                .unwrap_err()
                .contains("unknown op_code 12")
        );
        assert!(
            decode("{\"op_code\":5,\"worker_id\":\"w\",\"trial_id\":0}")
                .unwrap_err()
                .contains("missing field `distribution`")
        );
        assert!(decode("not json").unwrap_err().contains("not JSON"));
        assert!(
            decode(
                "{\"op_code\":6,\"worker_id\":\"w\",\"trial_id\":0,\"state\":9,\"values\":null}"
            )
            .unwrap_err()
            .contains("state 9")
        );
    }
}
