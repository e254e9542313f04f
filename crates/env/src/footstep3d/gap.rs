//! The gap between the 2D footstep model and the simulated robot (issue 7, thesis §9): for
//! random actions, where `Footstep2d`'s geometry puts each flying foot versus where the
//! simulated foot lands.
//!
//! Per single step the prediction starts from the simulated support foot, so errors do not
//! accumulate: the left step is predicted from the right foot before the double step, the right
//! step from where the left foot stands after it. The error is the landed foot in the
//! predicted foot's frame: forward and lateral offsets, the position error and the yaw error.

use super::{Footstep3d, Footstep3dConfig, Footstep3dOptions};
use crate::api::{Env, EnvError};
use crate::footstep::task::ACTION_DIM;
use crate::seeding::rng_for;
use rand::RngExt;
use walk::{Foot, FootstepGeometry, Pose2};

/// Mean, standard deviation and largest absolute value of a sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Standard deviation (population).
    pub std: f64,
    /// Largest absolute value.
    pub max_abs: f64,
}

impl Stats {
    /// The statistics of `values` (all zero for none).
    pub fn of(values: &[f64]) -> Stats {
        if values.is_empty() {
            return Stats::default();
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        Stats {
            mean,
            std: var.sqrt(),
            max_abs: values.iter().fold(0.0, |m, v| m.max(v.abs())),
        }
    }
}

/// The errors of one footstep model against the simulation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GapRow {
    /// Landed − predicted along the predicted foot's forward axis [m].
    pub forward: Stats,
    /// Landed − predicted along the predicted foot's left axis [m].
    pub lateral: Stats,
    /// Distance between landed and predicted position [m].
    pub position: Stats,
    /// Landed − predicted yaw [rad].
    pub yaw: Stats,
}

/// The whole measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct GapReport {
    /// Single steps measured (both feet; steps of a double step that fell are left out).
    pub single_steps: usize,
    /// Double steps that ended in a fall (and were left out).
    pub falls: usize,
    /// Against `Footstep2d`'s default geometry (no foot-separation clamp).
    pub footstep2d: GapRow,
    /// Against the geometry with the 0.12 m foot-separation clamp the walking engine applies.
    pub clamped: GapRow,
}

impl GapReport {
    /// The measurement as text: a line on what was measured, then a markdown table of each
    /// model's errors.
    pub fn markdown(&self) -> String {
        let mut text = format!(
            "2D model vs simulated feet: {} single steps ({} double steps fell and are left out)\n\n\
             | model | error | mean | std | max abs |\n|---|---|---|---|---|\n",
            self.single_steps, self.falls
        );
        for (model, row) in [
            ("footstep2d", &self.footstep2d),
            ("with 0.12 m clamp", &self.clamped),
        ] {
            for (name, s, unit) in [
                ("forward", &row.forward, "m"),
                ("lateral", &row.lateral, "m"),
                ("position", &row.position, "m"),
                ("yaw", &row.yaw, "rad"),
            ] {
                text += &format!(
                    "| {model} | {name} [{unit}] | {:.4} | {:.4} | {:.4} |\n",
                    s.mean, s.std, s.max_abs
                );
            }
        }
        text
    }
}

/// Samples `double_steps` random actions, uniform in [−1, 1]⁶, in a `Footstep3d` with the
/// physics and robot of `options` and no obstacles (episodes restart on any end), and
/// compares each single step with the 2D model.
pub fn measure(
    options: Footstep3dOptions,
    double_steps: usize,
    seed: u64,
) -> Result<GapReport, EnvError> {
    let mut rng = rng_for(seed, 1);
    let actions: Vec<[f32; ACTION_DIM]> = (0..double_steps)
        .map(|_| std::array::from_fn(|_| rng.random_range(-1.0..=1.0)))
        .collect();
    measure_actions(options, &actions, seed)
}

/// The fixed set of moderate double steps the gap is bounded on (`crates/env/tests/
/// footstep_gap.rs`, `cli bench gap --moderate`): 40 actions, each component a fixed
/// pseudo-random value in [−0.4, 0.4], i.e. within 40 % of the limits around the middle.
pub fn moderate_actions() -> Vec<[f32; ACTION_DIM]> {
    (0..40u32)
        .map(|k| std::array::from_fn(|i| ((k * 7 + i as u32 * 13) % 17) as f32 / 20.0 - 0.4))
        .collect()
}

/// Takes the double steps `actions` in order (an episode seeded with `seed`, restarted on any
/// end) and compares each single step with the 2D model.
pub fn measure_actions(
    options: Footstep3dOptions,
    actions: &[[f32; ACTION_DIM]],
    seed: u64,
) -> Result<GapReport, EnvError> {
    let mut env = Footstep3d::new(Footstep3dConfig {
        options,
        ..Footstep3dConfig::new(false, false)
    })?;
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset(Some(seed), &mut obs)?;
    let free = FootstepGeometry::default();
    let clamp = FootstepGeometry {
        min_foot_separation: Some(FootstepGeometry::MIN_FOOT_SEPARATION),
        ..free
    };
    let mut errors: [Vec<[f64; 4]>; 2] = [Vec::new(), Vec::new()];
    let mut falls = 0;
    for a in actions {
        let before = env.feet();
        let t = env.step(a, &mut obs)?;
        let after = env.feet();
        if env.robot().fallen() {
            falls += 1;
        } else {
            let a = a.map(f64::from);
            for (geometry, errors) in [free, clamp].iter().zip(&mut errors) {
                let left = geometry.scale([a[0], a[1], a[2]]);
                let right = geometry.scale([a[3], a[4], a[5]]);
                let predicted = [
                    (geometry.place(&before.right, Foot::Left, &left), after.left),
                    (
                        geometry.place(&after.left, Foot::Right, &right),
                        after.right,
                    ),
                ];
                for (p, landed) in predicted {
                    errors.push(error(&p, &landed));
                }
            }
        }
        if t.done() {
            env.reset(None, &mut obs)?;
        }
    }
    let row = |e: &[[f64; 4]]| {
        let column = |k: usize| Stats::of(&e.iter().map(|v| v[k]).collect::<Vec<_>>());
        GapRow {
            forward: column(0),
            lateral: column(1),
            position: column(2),
            yaw: column(3),
        }
    };
    Ok(GapReport {
        single_steps: errors[0].len(),
        falls,
        footstep2d: row(&errors[0]),
        clamped: row(&errors[1]),
    })
}

/// Forward, lateral, position and yaw error of `landed` against `predicted`.
fn error(predicted: &Pose2, landed: &Pose2) -> [f64; 4] {
    let d = predicted.to_local(landed);
    [d.x, d.y, d.x.hypot(d.y), d.theta]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_a_known_sample() {
        let s = Stats::of(&[1.0, -3.0, 2.0]);
        assert_eq!(s.mean, 0.0);
        assert!((s.std - (14.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(s.max_abs, 3.0);
        assert_eq!(Stats::of(&[]), Stats::default());
    }

    #[test]
    fn error_is_in_the_predicted_foots_frame() {
        let predicted = Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2);
        // 2 cm further along the predicted heading (world +y), 1 cm to its right (world +x).
        let landed = Pose2::new(1.01, 1.02, std::f64::consts::FRAC_PI_2 + 0.1);
        let e = error(&predicted, &landed);
        assert!(
            (e[0] - 0.02).abs() < 1e-12 && (e[1] + 0.01).abs() < 1e-12,
            "{e:?}"
        );
        assert!((e[2] - 0.0005f64.sqrt()).abs() < 1e-12 && (e[3] - 0.1).abs() < 1e-12);
    }
}
