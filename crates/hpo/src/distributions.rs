//! Search-space distributions (Optuna's `FloatDistribution`, `IntDistribution`,
//! `CategoricalDistribution`), parameter values and their internal representation.
//!
//! Every parameter value has an *internal* representation, an `f64`, which is what storages keep
//! and samplers model: the value itself for numbers, the index of the choice for categoricals.

use serde_json::{Value, json};

use crate::error::{Error, Result};

mod choice;
mod grid;

pub use choice::Choice;
use grid::snap_high;

/// A parameter's value as the objective sees it (Optuna's "external representation").
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// The value of a float parameter.
    Float(f64),
    /// The value of an integer parameter.
    Int(i64),
    /// The chosen value of a categorical parameter.
    Choice(Choice),
}

impl ParamValue {
    /// The value as `f64`: floats and integers as numbers, numeric choices too; `None` otherwise.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Float(v) => Some(*v),
            ParamValue::Int(v) => Some(*v as f64),
            ParamValue::Choice(Choice::Float(v)) => Some(*v),
            ParamValue::Choice(Choice::Int(v)) => Some(*v as f64),
            ParamValue::Choice(_) => None,
        }
    }

    /// The value as JSON, as Optuna writes it in `tpe:relative_params` and in CSV exports.
    pub fn to_json(&self) -> Value {
        match self {
            ParamValue::Float(v) => json!(v),
            ParamValue::Int(v) => json!(v),
            ParamValue::Choice(c) => serde_json::to_value(c).unwrap_or(Value::Null),
        }
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamValue::Float(v) => write!(f, "{}", py_float_repr(*v)),
            ParamValue::Int(v) => write!(f, "{v}"),
            ParamValue::Choice(c) => write!(f, "{c}"),
        }
    }
}

/// A float parameter on `[low, high]`, optionally log-uniform or on a grid of `step`.
#[derive(Debug, Clone, PartialEq)]
pub struct FloatDistribution {
    /// Lower bound (inclusive).
    pub low: f64,
    /// Upper bound (inclusive; lowered onto the grid when a step is given, as Optuna does).
    pub high: f64,
    /// Whether the parameter is searched on a log scale.
    pub log: bool,
    /// Grid spacing, if the parameter is discretised.
    pub step: Option<f64>,
}

/// An integer parameter on `[low, high]` with a `step`, optionally log-scaled (step 1 only).
#[derive(Debug, Clone, PartialEq)]
pub struct IntDistribution {
    /// Lower bound (inclusive).
    pub low: i64,
    /// Upper bound (inclusive; lowered onto the grid of `step`).
    pub high: i64,
    /// Whether the parameter is searched on a log scale.
    pub log: bool,
    /// Grid spacing, at least 1.
    pub step: i64,
}

/// A categorical parameter: one of `choices`, stored as the choice's index.
#[derive(Debug, Clone, PartialEq)]
pub struct CategoricalDistribution {
    /// The choices, in order; never empty.
    pub choices: Vec<Choice>,
}

/// The distribution of one parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// A float parameter.
    Float(FloatDistribution),
    /// An integer parameter.
    Int(IntDistribution),
    /// A categorical parameter.
    Categorical(CategoricalDistribution),
}

fn invalid(param: &str, reason: String) -> Error {
    Error::InvalidDistribution {
        param: param.to_owned(),
        reason,
    }
}

impl FloatDistribution {
    /// A checked float distribution; `param` only names the parameter in errors.
    pub fn new(param: &str, low: f64, high: f64, log: bool, step: Option<f64>) -> Result<Self> {
        if !low.is_finite() || !high.is_finite() {
            return Err(invalid(
                param,
                format!("bounds must be finite, got [{low}, {high}]"),
            ));
        }
        if low > high {
            return Err(invalid(param, format!("low {low} is above high {high}")));
        }
        if log && low <= 0.0 {
            return Err(invalid(
                param,
                format!("a log scale needs low > 0, got low {low}"),
            ));
        }
        let mut high = high;
        if let Some(s) = step {
            if log {
                return Err(invalid(
                    param,
                    "a log scale and a step cannot be combined".into(),
                ));
            }
            if !(s > 0.0 && s.is_finite()) {
                return Err(invalid(param, format!("step must be positive, got {s}")));
            }
            high = snap_high(low, high, s);
        }
        Ok(Self {
            low,
            high,
            log,
            step,
        })
    }
}

impl IntDistribution {
    /// A checked integer distribution; `param` only names the parameter in errors.
    pub fn new(param: &str, low: i64, high: i64, log: bool, step: i64) -> Result<Self> {
        if low > high {
            return Err(invalid(param, format!("low {low} is above high {high}")));
        }
        if step < 1 {
            return Err(invalid(
                param,
                format!("step must be at least 1, got {step}"),
            ));
        }
        if log && step != 1 {
            return Err(invalid(
                param,
                format!("a log scale needs step 1, got {step}"),
            ));
        }
        if log && low < 1 {
            return Err(invalid(
                param,
                format!("a log scale needs low >= 1, got {low}"),
            ));
        }
        let high = low + (high - low) / step * step;
        Ok(Self {
            low,
            high,
            log,
            step,
        })
    }
}

impl CategoricalDistribution {
    /// A checked categorical distribution; `param` only names the parameter in errors.
    pub fn new(param: &str, choices: Vec<Choice>) -> Result<Self> {
        if choices.is_empty() {
            return Err(invalid(param, "there must be at least one choice".into()));
        }
        Ok(Self { choices })
    }
}

/// A numerical distribution seen as a continuous interval where samplers work (Optuna's
/// "adapted" bounds): log applied, and a step widened by half a step at each end so that every
/// grid point gets an equal share; [`NumericSpace::round`] maps a point back onto the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NumericSpace {
    /// The distribution's lower bound, untransformed.
    pub low: f64,
    /// The distribution's upper bound, untransformed.
    pub high: f64,
    /// The grid spacing, if any (1 for integers).
    pub step: Option<f64>,
    /// Whether the sampling space is logarithmic.
    pub log: bool,
}

impl NumericSpace {
    /// The lower end of the sampling interval.
    pub fn adapted_low(&self) -> f64 {
        let lo = self.low - self.step.unwrap_or(0.0) / 2.0;
        if self.log { lo.ln() } else { lo }
    }

    /// The upper end of the sampling interval.
    pub fn adapted_high(&self) -> f64 {
        let hi = self.high + self.step.unwrap_or(0.0) / 2.0;
        if self.log { hi.ln() } else { hi }
    }

    /// Maps an internal value into the sampling space (the log, where it applies).
    pub fn transform(&self, internal: f64) -> f64 {
        if self.log { internal.ln() } else { internal }
    }

    /// Maps a point of the sampling interval to an internal value: undoes the log, rounds onto
    /// the grid (half to even, as NumPy does for Optuna's TPE) and clips to the bounds.
    pub fn round(&self, x: f64) -> f64 {
        let v = if self.log { x.exp() } else { x };
        let v = match self.step {
            Some(s) => self.low + ((v - self.low) / s).round_ties_even() * s,
            None => v,
        };
        v.clamp(self.low, self.high)
    }
}

impl Distribution {
    /// The sampling space of a numerical distribution; `None` for a categorical one.
    pub fn numeric_space(&self) -> Option<NumericSpace> {
        match self {
            Distribution::Float(d) => Some(NumericSpace {
                low: d.low,
                high: d.high,
                step: d.step,
                log: d.log,
            }),
            Distribution::Int(d) => Some(NumericSpace {
                low: d.low as f64,
                high: d.high as f64,
                step: Some(d.step as f64),
                log: d.log,
            }),
            Distribution::Categorical(_) => None,
        }
    }

    /// Whether the distribution admits one value only (such parameters are not modelled).
    pub fn single(&self) -> bool {
        match self {
            Distribution::Float(d) => d.low == d.high,
            Distribution::Int(d) => d.low == d.high,
            Distribution::Categorical(d) => d.choices.len() == 1,
        }
    }

    /// The internal value of a [`Self::single`] distribution: its low bound or first choice.
    pub fn single_internal(&self) -> f64 {
        match self {
            Distribution::Float(d) => d.low,
            Distribution::Int(d) => d.low as f64,
            Distribution::Categorical(_) => 0.0,
        }
    }

    /// Whether an internal value lies in the distribution (on its grid, within its choices).
    pub fn contains(&self, internal: f64) -> bool {
        match self {
            Distribution::Float(d) => {
                if !(d.low..=d.high).contains(&internal) {
                    return false;
                }
                match d.step {
                    Some(s) => {
                        let k = (internal - d.low) / s;
                        (k - k.round()).abs() < 1e-8
                    }
                    None => true,
                }
            }
            Distribution::Int(d) => {
                internal.fract() == 0.0
                    && (d.low as f64..=d.high as f64).contains(&internal)
                    && (internal as i64 - d.low) % d.step == 0
            }
            Distribution::Categorical(d) => {
                internal.fract() == 0.0 && internal >= 0.0 && (internal as usize) < d.choices.len()
            }
        }
    }

    /// The value the objective sees for an internal value.
    pub fn to_external(&self, internal: f64) -> ParamValue {
        match self {
            Distribution::Float(_) => ParamValue::Float(internal),
            Distribution::Int(_) => ParamValue::Int(internal.round() as i64),
            Distribution::Categorical(d) => {
                let i = (internal.max(0.0) as usize).min(d.choices.len() - 1);
                ParamValue::Choice(d.choices[i].clone())
            }
        }
    }

    /// The internal value of an external one; an error names the value if it does not fit.
    pub fn to_internal(&self, value: &ParamValue) -> Result<f64> {
        let bad = || Error::InvalidValue(format!("{value} does not fit {}", self.to_optuna_json()));
        let internal = match (self, value) {
            (Distribution::Float(_), v) => v.as_f64().ok_or_else(bad)?,
            (Distribution::Int(_), ParamValue::Int(v)) => *v as f64,
            (Distribution::Int(_), ParamValue::Float(v)) if v.fract() == 0.0 => *v,
            (Distribution::Categorical(d), ParamValue::Choice(c)) => {
                d.choices.iter().position(|x| x == c).ok_or_else(bad)? as f64
            }
            _ => return Err(bad()),
        };
        if self.contains(internal) {
            Ok(internal)
        } else {
            Err(bad())
        }
    }

    /// Whether a parameter may change from `self` to `other` within one study: same kind, and
    /// the same choices for categoricals (Optuna's `check_distribution_compatibility`).
    pub fn compatible(&self, other: &Distribution) -> bool {
        match (self, other) {
            (Distribution::Float(a), Distribution::Float(b)) => a.log == b.log,
            (Distribution::Int(a), Distribution::Int(b)) => a.log == b.log,
            (Distribution::Categorical(a), Distribution::Categorical(b)) => a.choices == b.choices,
            _ => false,
        }
    }

    /// The distribution as Optuna's `distribution_to_json` writes it, byte for byte.
    pub fn to_optuna_json(&self) -> String {
        match self {
            Distribution::Float(d) => format!(
                "{{\"name\": \"FloatDistribution\", \"attributes\": {{\"step\": {}, \"low\": {}, \"high\": {}, \"log\": {}}}}}",
                d.step.map_or("null".to_owned(), py_float_repr),
                py_float_repr(d.low),
                py_float_repr(d.high),
                d.log
            ),
            Distribution::Int(d) => format!(
                "{{\"name\": \"IntDistribution\", \"attributes\": {{\"log\": {}, \"step\": {}, \"low\": {}, \"high\": {}}}}}",
                d.log, d.step, d.low, d.high
            ),
            Distribution::Categorical(d) => {
                let choices: Vec<String> = d.choices.iter().map(py_json_choice).collect();
                format!(
                    "{{\"name\": \"CategoricalDistribution\", \"attributes\": {{\"choices\": [{}]}}}}",
                    choices.join(", ")
                )
            }
        }
    }

    /// Parses Optuna's distribution JSON, including the distributions of Optuna before 3.0.
    pub fn from_optuna_json(text: &str) -> std::result::Result<Self, String> {
        let v: Value =
            serde_json::from_str(text).map_err(|e| format!("distribution `{text}`: {e}"))?;
        let name = v["name"]
            .as_str()
            .ok_or_else(|| format!("distribution `{text}` has no name"))?;
        let a = &v["attributes"];
        let f = |k: &str| {
            a[k].as_f64().ok_or_else(|| {
                format!("distribution `{text}`: attribute `{k}` is missing or not a number")
            })
        };
        let i = |k: &str| {
            a[k].as_i64()
                .or_else(|| a[k].as_f64().filter(|x| x.fract() == 0.0).map(|x| x as i64))
                .ok_or_else(|| {
                    format!("distribution `{text}`: attribute `{k}` is missing or not an integer")
                })
        };
        let log = a["log"].as_bool().unwrap_or(false);
        let res = match name {
            "FloatDistribution" => {
                let step = if a["step"].is_null() {
                    None
                } else {
                    Some(f("step")?)
                };
                FloatDistribution::new("", f("low")?, f("high")?, log, step)
                    .map(Distribution::Float)
            }
            "UniformDistribution" => FloatDistribution::new("", f("low")?, f("high")?, false, None)
                .map(Distribution::Float),
            "LogUniformDistribution" => {
                FloatDistribution::new("", f("low")?, f("high")?, true, None)
                    .map(Distribution::Float)
            }
            "DiscreteUniformDistribution" => {
                FloatDistribution::new("", f("low")?, f("high")?, false, Some(f("q")?))
                    .map(Distribution::Float)
            }
            "IntDistribution" => IntDistribution::new("", i("low")?, i("high")?, log, i("step")?)
                .map(Distribution::Int),
            "IntUniformDistribution" => {
                IntDistribution::new("", i("low")?, i("high")?, false, i("step").unwrap_or(1))
                    .map(Distribution::Int)
            }
            "IntLogUniformDistribution" => {
                IntDistribution::new("", i("low")?, i("high")?, true, 1).map(Distribution::Int)
            }
            "CategoricalDistribution" => {
                let choices: Vec<Choice> = serde_json::from_value(a["choices"].clone())
                    .map_err(|e| format!("distribution `{text}`: choices: {e}"))?;
                CategoricalDistribution::new("", choices).map(Distribution::Categorical)
            }
            other => return Err(format!("unknown distribution `{other}`")),
        };
        res.map_err(|e| format!("distribution `{text}`: {e}"))
    }
}

/// A choice written as Python's `json.dumps` writes it.
fn py_json_choice(c: &Choice) -> String {
    match c {
        Choice::Float(v) => py_float_repr(*v),
        other => serde_json::to_string(other).unwrap_or_else(|_| "null".to_owned()),
    }
}

/// A float written as Python's `repr` writes it: shortest round-trip digits, `1.0` rather than
/// `1`, exponent notation below 1e-4 and from 1e16 on with at least two exponent digits (`1e-05`).
pub fn py_float_repr(x: f64) -> String {
    if x.is_nan() {
        return "NaN".to_owned();
    }
    if x.is_infinite() {
        return if x > 0.0 {
            "Infinity".to_owned()
        } else {
            "-Infinity".to_owned()
        };
    }
    if x == 0.0 {
        return if x.is_sign_negative() {
            "-0.0".to_owned()
        } else {
            "0.0".to_owned()
        };
    }
    let sci = format!("{x:e}"); // shortest digits, e.g. "-1.2345e-5"
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    if (-4..16).contains(&exp) {
        let s = format!("{x}");
        if s.contains('.') { s } else { format!("{s}.0") }
    } else {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{mantissa}e{sign}{:02}", exp.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_print_as_python_repr() {
        for (x, s) in [
            (-10.0, "-10.0"),
            (1e-5, "1e-05"),
            (0.01, "0.01"),
            (1.0, "1.0"),
            (1e16, "1e+16"),
            (0.0001, "0.0001"),
            (123.456, "123.456"),
        ] {
            assert_eq!(py_float_repr(x), s);
        }
    }

    #[test]
    fn optuna_json_round_trips_byte_for_byte() {
        for text in [
            r#"{"name": "FloatDistribution", "attributes": {"step": null, "low": 1e-05, "high": 1.0, "log": true}}"#,
            r#"{"name": "FloatDistribution", "attributes": {"step": 0.01, "low": 0.8, "high": 1.0, "log": false}}"#,
            r#"{"name": "IntDistribution", "attributes": {"log": false, "step": 64, "low": 64, "high": 2048}}"#,
            r#"{"name": "CategoricalDistribution", "attributes": {"choices": ["tanh", "relu"]}}"#,
        ] {
            assert_eq!(
                Distribution::from_optuna_json(text)
                    .unwrap()
                    .to_optuna_json(),
                text
            );
        }
    }

    #[test]
    fn invalid_distributions_are_refused_with_the_reason() {
        let e = FloatDistribution::new("lr", 1.0, 0.5, false, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("lr") && e.contains("above"), "{e}");
        let e = FloatDistribution::new("lr", 0.0, 1.0, true, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("low > 0"), "{e}");
        assert!(FloatDistribution::new("x", 0.0, 1.0, true, Some(0.1)).is_err());
        assert!(IntDistribution::new("n", 1, 10, true, 2).is_err());
        assert!(IntDistribution::new("n", 1, 10, false, 0).is_err());
        assert!(CategoricalDistribution::new("c", vec![]).is_err());
        // high is lowered onto the grid, as Optuna does.
        assert_eq!(IntDistribution::new("n", 0, 10, false, 3).unwrap().high, 9);
        assert!(
            (FloatDistribution::new("x", 0.0, 1.0, false, Some(0.3))
                .unwrap()
                .high
                - 0.9)
                .abs()
                < 1e-12
        );
    }
}
