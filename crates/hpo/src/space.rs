//! Search spaces as data: a table of parameters (name, range, log scale or choices) that a
//! trial samples ([`Param::suggest`]) and the docs print ([`markdown`]), so a space is
//! written once.

use crate::error::Result;
use crate::trial::Trial;

/// The values a parameter may take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// A float in [low, high], uniform or log-uniform.
    Float {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
        /// Log-uniform.
        log: bool,
    },
    /// An integer in [low, high], uniform or log-uniform.
    Int {
        /// Lower bound.
        low: i64,
        /// Upper bound.
        high: i64,
        /// Log-uniform.
        log: bool,
    },
    /// One of these floats.
    Floats(&'static [f64]),
    /// One of these integers.
    Ints(&'static [i64]),
    /// One of these names.
    Names(&'static [&'static str]),
}

/// A parameter of a search space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Param {
    /// Its name in the study (and in the journal).
    pub name: &'static str,
    /// What it may be.
    pub range: Range,
}

/// A sampled value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// Of a float range or float choices.
    Float(f64),
    /// Of an integer range or integer choices.
    Int(i64),
    /// Of named choices.
    Name(&'static str),
}

impl Value {
    /// The value as a float (integers converted; a name is NaN).
    pub fn float(self) -> f64 {
        match self {
            Value::Float(v) => v,
            Value::Int(v) => v as f64,
            Value::Name(_) => f64::NAN,
        }
    }

    /// The value as an integer (floats rounded; a name is 0).
    pub fn int(self) -> i64 {
        match self {
            Value::Float(v) => v.round() as i64,
            Value::Int(v) => v,
            Value::Name(_) => 0,
        }
    }

    /// The name, for named choices ("" otherwise).
    pub fn name(self) -> &'static str {
        match self {
            Value::Name(n) => n,
            _ => "",
        }
    }
}

impl Param {
    /// A uniform float.
    pub const fn float(name: &'static str, low: f64, high: f64) -> Self {
        Param {
            name,
            range: Range::Float {
                low,
                high,
                log: false,
            },
        }
    }

    /// A log-uniform float.
    pub const fn float_log(name: &'static str, low: f64, high: f64) -> Self {
        Param {
            name,
            range: Range::Float {
                low,
                high,
                log: true,
            },
        }
    }

    /// A uniform integer.
    pub const fn int(name: &'static str, low: i64, high: i64) -> Self {
        Param {
            name,
            range: Range::Int {
                low,
                high,
                log: false,
            },
        }
    }

    /// One of `choices`.
    pub const fn names(name: &'static str, choices: &'static [&'static str]) -> Self {
        Param {
            name,
            range: Range::Names(choices),
        }
    }

    /// Samples the parameter in `trial`.
    pub fn suggest(&self, trial: &mut Trial) -> Result<Value> {
        Ok(match self.range {
            Range::Float { low, high, log } => Value::Float(if log {
                trial.suggest_float_log(self.name, low, high)?
            } else {
                trial.suggest_float(self.name, low, high)?
            }),
            Range::Int { low, high, log } => Value::Int(if log {
                trial.suggest_int_log(self.name, low, high)?
            } else {
                trial.suggest_int(self.name, low, high)?
            }),
            Range::Floats(c) => Value::Float(trial.suggest_categorical(self.name, c)?),
            Range::Ints(c) => Value::Int(trial.suggest_categorical(self.name, c)?),
            Range::Names(c) => Value::Name(trial.suggest_categorical(self.name, c)?),
        })
    }

    /// `value` moved into the range (the nearest bound, or the first choice if it is not
    /// one), as the JSON a fixed trial (`enqueue_trial`) takes.
    pub fn fixed(&self, value: Value) -> serde_json::Value {
        match self.range {
            Range::Float { low, high, .. } => serde_json::json!(value.float().clamp(low, high)),
            Range::Int { low, high, .. } => serde_json::json!(value.int().clamp(low, high)),
            Range::Floats(c) => serde_json::json!(
                c.iter()
                    .copied()
                    .find(|&x| x == value.float())
                    .unwrap_or(c[0])
            ),
            Range::Ints(c) => {
                serde_json::json!(
                    c.iter()
                        .copied()
                        .find(|&x| x == value.int())
                        .unwrap_or(c[0])
                )
            }
            Range::Names(c) => {
                serde_json::json!(
                    c.iter()
                        .copied()
                        .find(|&x| x == value.name())
                        .unwrap_or(c[0])
                )
            }
        }
    }

    /// The range in words: `[0.1, 0.25]`, `log [1e-05, 0.002]`, `{tanh, relu}`.
    pub fn describe(&self) -> String {
        let list = |items: Vec<String>| format!("{{{}}}", items.join(", "));
        match self.range {
            Range::Float { low, high, log } => {
                format!("{}[{low}, {high}]", if log { "log " } else { "" })
            }
            Range::Int { low, high, log } => {
                format!("{}{low}..={high}", if log { "log " } else { "" })
            }
            Range::Floats(c) => list(c.iter().map(f64::to_string).collect()),
            Range::Ints(c) => list(c.iter().map(i64::to_string).collect()),
            Range::Names(c) => list(c.iter().map(|s| s.to_string()).collect()),
        }
    }
}

/// The space as a markdown table (name, range), for the docs.
pub fn markdown(space: &[Param]) -> String {
    let mut text = String::from("| parameter | range |\n|---|---|\n");
    for p in space {
        text += &format!("| `{}` | {} |\n", p.name, p.describe());
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_values_are_moved_into_their_range_and_the_table_names_every_parameter() {
        let lr = Param::float_log("lr", 1e-5, 1e-2);
        assert_eq!(lr.fixed(Value::Float(1.0)), serde_json::json!(1e-2));
        let epochs = Param {
            name: "n_epochs",
            range: Range::Ints(&[1, 5, 10]),
        };
        assert_eq!(epochs.fixed(Value::Int(5)), serde_json::json!(5));
        assert_eq!(epochs.fixed(Value::Int(7)), serde_json::json!(1));
        let act = Param::names("act", &["tanh", "relu"]);
        assert_eq!(act.fixed(Value::Name("relu")), serde_json::json!("relu"));
        let table = markdown(&[lr, epochs, act, Param::int("k", 2, 20)]);
        assert_eq!(table.lines().count(), 2 + 4, "{table}");
        assert!(table.contains("| `lr` | log [0.00001, 0.01] |"), "{table}");
        assert!(table.contains("| `n_epochs` | {1, 5, 10} |"), "{table}");
        assert!(table.contains("| `k` | 2..=20 |"), "{table}");
    }
}
