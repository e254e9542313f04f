//! The choices of a categorical parameter.

use super::py_float_repr;
use serde::{Deserialize, Serialize};

/// One choice of a categorical parameter: JSON's scalar types, as Optuna allows. Equality is
/// Python's: numbers compare by value across types (`1 == 1.0 == true`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Choice {
    /// `None` in Python, `null` in JSON.
    Null,
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A floating-point number.
    Float(f64),
    /// A string.
    Str(String),
}

impl Choice {
    /// The value of a number (or boolean) choice, as Python compares them.
    fn number(&self) -> Option<f64> {
        match *self {
            Choice::Bool(b) => Some(f64::from(u8::from(b))),
            Choice::Int(i) => Some(i as f64),
            Choice::Float(f) => Some(f),
            Choice::Null | Choice::Str(_) => None,
        }
    }
}

impl PartialEq for Choice {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Choice::Null, Choice::Null) => true,
            (Choice::Str(a), Choice::Str(b)) => a == b,
            _ => match (self.number(), other.number()) {
                (Some(a), Some(b)) => a == b,
                _ => false,
            },
        }
    }
}

impl From<&str> for Choice {
    fn from(s: &str) -> Self {
        Choice::Str(s.to_owned())
    }
}
impl From<String> for Choice {
    fn from(s: String) -> Self {
        Choice::Str(s)
    }
}
impl From<i64> for Choice {
    fn from(v: i64) -> Self {
        Choice::Int(v)
    }
}
impl From<i32> for Choice {
    fn from(v: i32) -> Self {
        Choice::Int(v.into())
    }
}
impl From<f64> for Choice {
    fn from(v: f64) -> Self {
        Choice::Float(v)
    }
}
impl From<bool> for Choice {
    fn from(v: bool) -> Self {
        Choice::Bool(v)
    }
}

impl std::fmt::Display for Choice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Choice::Null => write!(f, "None"),
            Choice::Bool(b) => write!(f, "{}", if *b { "True" } else { "False" }),
            Choice::Int(v) => write!(f, "{v}"),
            Choice::Float(v) => write!(f, "{}", py_float_repr(*v)),
            Choice::Str(s) => write!(f, "{s}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_choices_compare_by_value_as_in_python() {
        assert_eq!(Choice::Int(1), Choice::Float(1.0));
        assert_eq!(Choice::Bool(true), Choice::Int(1));
        assert_ne!(Choice::Int(1), Choice::Float(1.5));
        assert_ne!(Choice::Str("1".into()), Choice::Int(1));
        assert_eq!(Choice::Null, Choice::Null);
    }
}
