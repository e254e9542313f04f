//! Standard test functions for checking samplers (and for `cli bench tpe`), each with its
//! search space and known minimum. All are minimised.

use crate::error::Result;
use crate::trial::{Trial, TrialError};

/// A benchmark objective with its known optimum.
#[derive(Debug, Clone, Copy)]
pub struct TestFunction {
    /// Short name (`sphere`, `branin`, `hartmann6`, `rosenbrock`, `mixed`).
    pub name: &'static str,
    /// The global minimum's value.
    pub minimum: f64,
    /// Suggests the parameters from `trial` and evaluates the function.
    pub objective: fn(&mut Trial) -> Result<f64, TrialError>,
}

/// All test functions.
pub const ALL: [TestFunction; 5] = [SPHERE, BRANIN, HARTMANN6, ROSENBROCK, MIXED];

/// The test function named `name`, if there is one.
pub fn by_name(name: &str) -> Option<TestFunction> {
    ALL.into_iter().find(|f| f.name == name)
}

/// The test function named `name`, or an error listing the names there are.
pub fn named(name: &str) -> Result<TestFunction, String> {
    by_name(name).ok_or_else(|| {
        let names: Vec<&str> = ALL.iter().map(|f| f.name).collect();
        format!("{name}: not one of {}", names.join(", "))
    })
}

/// Sphere in 5 dimensions on [−5, 5]⁵: Σ xᵢ², minimum 0 at the origin.
pub const SPHERE: TestFunction = TestFunction {
    name: "sphere",
    minimum: 0.0,
    objective: |t| {
        let mut s = 0.0;
        for i in 0..5 {
            let x = t.suggest_float(&format!("x{i}"), -5.0, 5.0)?;
            s += x * x;
        }
        Ok(s)
    },
};

/// Branin on x₁ ∈ [−5, 10], x₂ ∈ [0, 15]; minimum 0.397887 at three points.
pub const BRANIN: TestFunction = TestFunction {
    name: "branin",
    minimum: 0.397_887_357_729_738,
    objective: |t| {
        let x1 = t.suggest_float("x1", -5.0, 10.0)?;
        let x2 = t.suggest_float("x2", 0.0, 15.0)?;
        Ok(branin(x1, x2))
    },
};

/// The Branin function.
pub fn branin(x1: f64, x2: f64) -> f64 {
    use std::f64::consts::PI;
    let b = 5.1 / (4.0 * PI * PI);
    let c = 5.0 / PI;
    let t = 1.0 / (8.0 * PI);
    (x2 - b * x1 * x1 + c * x1 - 6.0).powi(2) + 10.0 * (1.0 - t) * x1.cos() + 10.0
}

/// Hartmann-6 on [0, 1]⁶; minimum −3.32237.
pub const HARTMANN6: TestFunction = TestFunction {
    name: "hartmann6",
    minimum: -3.322_368_011_415_51,
    objective: |t| {
        let mut x = [0.0; 6];
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = t.suggest_float(&format!("x{i}"), 0.0, 1.0)?;
        }
        Ok(hartmann6(&x))
    },
};

/// The Hartmann-6 function.
pub fn hartmann6(x: &[f64; 6]) -> f64 {
    const ALPHA: [f64; 4] = [1.0, 1.2, 3.0, 3.2];
    const A: [[f64; 6]; 4] = [
        [10.0, 3.0, 17.0, 3.5, 1.7, 8.0],
        [0.05, 10.0, 17.0, 0.1, 8.0, 14.0],
        [3.0, 3.5, 1.7, 10.0, 17.0, 8.0],
        [17.0, 8.0, 0.05, 10.0, 0.1, 14.0],
    ];
    const P: [[f64; 6]; 4] = [
        [1312.0, 1696.0, 5569.0, 124.0, 8283.0, 5886.0],
        [2329.0, 4135.0, 8307.0, 3736.0, 1004.0, 9991.0],
        [2348.0, 1451.0, 3522.0, 2883.0, 3047.0, 6650.0],
        [4047.0, 8828.0, 8732.0, 5743.0, 1091.0, 381.0],
    ];
    -(0..4)
        .map(|i| {
            let e: f64 = (0..6)
                .map(|j| A[i][j] * (x[j] - 1e-4 * P[i][j]).powi(2))
                .sum();
            ALPHA[i] * (-e).exp()
        })
        .sum::<f64>()
}

/// Rosenbrock in 2 dimensions on [−2, 2]²; minimum 0 at (1, 1).
pub const ROSENBROCK: TestFunction = TestFunction {
    name: "rosenbrock",
    minimum: 0.0,
    objective: |t| {
        let x = t.suggest_float("x", -2.0, 2.0)?;
        let y = t.suggest_float("y", -2.0, 2.0)?;
        Ok(100.0 * (y - x * x).powi(2) + (1.0 - x).powi(2))
    },
};

/// A mixed space: a log float, a stepped int and a categorical; minimum 0 at lr = 1e-3,
/// n = 7, kind = "b".
pub const MIXED: TestFunction = TestFunction {
    name: "mixed",
    minimum: 0.0,
    objective: |t| {
        let lr = t.suggest_float_log("lr", 1e-5, 1.0)?;
        let n = t.suggest_int_step("n", 1, 21, 2)?;
        let kind = t.suggest_categorical("kind", &["a", "b", "c"])?;
        let penalty = match kind {
            "b" => 0.0,
            "a" => 1.0,
            _ => 2.0,
        };
        Ok((lr.log10() + 3.0).powi(2) + ((n - 7) as f64 / 4.0).powi(2) + penalty)
    },
};
