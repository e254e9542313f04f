//! The walking engine's parameters, with the Wolfgang-OP's 2022 simulator values as default.
//!
//! Names and meaning follow the Bit-Bots Quintic Walk (thesis §3.3); the default values are
//! `reference/quintic_walk/2022_bitbots_motion/walking_wolfgang_simulator.yaml`, the set the
//! thesis walked with in Webots. Not carried over: the walk-kick (`kick_*`), the IMU,
//! foot-pressure and effort stabilisation (all disabled in that set, and by the thesis), the
//! node's update rate (the caller chooses `dt`) and `max_step_*` (10000 there, i.e. no limit;
//! our velocity mode clamps to [`StepLimits`] instead).

use crate::footstep::{FootstepGeometry, StepLimits};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// An invalid walking parameter: which one, its value and what is allowed.
#[derive(Debug, Error, PartialEq)]
#[error("walking parameter `{field}` = {value} is invalid: it must be {allowed}")]
pub struct ParamError {
    /// The parameter's name, as in the config file.
    pub field: &'static str,
    /// The value given.
    pub value: f64,
    /// The allowed range, in words.
    pub allowed: &'static str,
}

/// Parameters of the quintic walking engine (lengths in metres, angles in radians; "phase"
/// parameters are fractions of a single step's single-support time unless said otherwise).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WalkParams {
    /// Full walking cycles (double steps) per second; the period is `T = 1 / freq`.
    pub freq: f64,
    /// Fraction of each single step spent with both feet on the ground, in [0, 1).
    pub double_support_ratio: f64,
    /// Lateral distance between the feet at rest, `d_s` (spec §1).
    pub foot_distance: f64,
    /// Height of the flying foot's apex above the ground.
    pub foot_rise: f64,
    /// When the flying foot reaches its apex, as a fraction of single support, in (0, 1).
    pub foot_apex_phase: f64,
    /// Fraction of single support for which the foot holds its apex height, in [0, 1).
    pub foot_z_pause: f64,
    /// When the flying foot is put down, as a fraction of single support, in (0, 1].
    pub foot_put_down_phase: f64,
    /// Height of the foot at put-down (only used when `foot_put_down_phase` < 1).
    pub foot_put_down_z_offset: f64,
    /// Roll of the flying foot at put-down, with sign + while the left foot supports and −
    /// while the right one does (only used when `foot_put_down_phase` < 1).
    pub foot_put_down_roll_offset: f64,
    /// When the foot overshoots its target, as a fraction of the put-down time, in (0, 1].
    pub foot_overshoot_phase: f64,
    /// Overshoot beyond the target as a fraction of the step, ≥ 0.
    pub foot_overshoot_ratio: f64,
    /// Height of the trunk (torso origin) above the support sole.
    pub trunk_height: f64,
    /// Pitch of the trunk while walking in place.
    pub trunk_pitch: f64,
    /// Extra trunk pitch per metre of forward step.
    pub trunk_pitch_p_coef_forward: f64,
    /// Extra trunk pitch per radian of turning step.
    pub trunk_pitch_p_coef_turn: f64,
    /// Lateral trunk swing as a fraction of the way to the support foot's centre line.
    pub trunk_swing: f64,
    /// Time offset of the trunk's lateral swing relative to the steps, in half periods, in
    /// [−0.5, 0.5].
    pub trunk_phase: f64,
    /// Fraction of a half period the trunk pauses at each lateral apex, in [0, 1).
    pub trunk_pause: f64,
    /// Forward offset of the trunk from the feet's centre.
    pub trunk_x_offset: f64,
    /// Leftward offset of the trunk from the feet's centre.
    pub trunk_y_offset: f64,
    /// Extra forward trunk offset per metre of forward step.
    pub trunk_x_offset_p_coef_forward: f64,
    /// Extra forward trunk offset per radian of turning step.
    pub trunk_x_offset_p_coef_turn: f64,
    /// Vertical bounce of the trunk during single support.
    pub trunk_z_movement: f64,
    /// Factor on the trunk swing during the first step (and the start movement before it).
    pub first_step_swing_factor: f64,
    /// `trunk_phase` during the first step, in [−0.5, 0.5].
    pub first_step_trunk_phase: f64,
    /// Velocity mode: factor on the forward step computed from the velocity.
    pub x_speed_multiplier: f64,
    /// Velocity mode: factor on the lateral step computed from the velocity.
    pub y_speed_multiplier: f64,
    /// Velocity mode: factor on the turning step computed from the velocity.
    pub yaw_speed_multiplier: f64,
    /// Velocity mode: the largest single step in each component (thesis §5.4).
    pub step_limits: StepLimits,
    /// The flying foot never lands laterally closer than this to the support foot (spec §1).
    pub min_foot_separation: f64,
}

impl Default for WalkParams {
    /// The 2022 Wolfgang-OP simulator set (`walking_wolfgang_simulator.yaml`), with
    /// `foot_distance` rounded to spec §1's 0.1799 (the file has 0.179900277671633) so that
    /// the 2D and 3D environments share one footstep model.
    fn default() -> Self {
        WalkParams {
            freq: 1.963_316_455_722_13,
            double_support_ratio: 0.026_428_200_214_017_1,
            foot_distance: FootstepGeometry::DEFAULT_FOOT_DISTANCE,
            foot_rise: 0.081_978_629_130_400_7,
            foot_apex_phase: 0.5,
            foot_z_pause: 0.0,
            foot_put_down_phase: 1.0,
            foot_put_down_z_offset: 0.0,
            foot_put_down_roll_offset: 0.0,
            foot_overshoot_phase: 1.0,
            foot_overshoot_ratio: 0.0,
            trunk_height: 0.394_780_002_666_927,
            trunk_pitch: 0.105_566_178_884_548,
            trunk_pitch_p_coef_forward: -0.186_068_274_875_133,
            trunk_pitch_p_coef_turn: -0.457_339_940_581_988,
            trunk_swing: 0.154_856_652_745_882,
            trunk_phase: -0.151_653_984_431_689,
            trunk_pause: 0.0,
            trunk_x_offset: 0.008_857_627_009_923_59,
            trunk_y_offset: 0.003_697_528_245_077_33,
            trunk_x_offset_p_coef_forward: 0.0,
            trunk_x_offset_p_coef_turn: 0.0,
            trunk_z_movement: 0.015_500_505_292_374_7,
            first_step_swing_factor: 1.805_913_865_874_88,
            first_step_trunk_phase: -0.5,
            x_speed_multiplier: 1.3,
            y_speed_multiplier: 1.5,
            yaw_speed_multiplier: 1.5,
            step_limits: StepLimits::default(),
            min_foot_separation: FootstepGeometry::MIN_FOOT_SEPARATION,
        }
    }
}

fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    allowed: &'static str,
) -> Result<(), ParamError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ParamError {
            field,
            value,
            allowed,
        })
    }
}

impl WalkParams {
    /// Duration of one single step, half the cycle period [s].
    pub fn half_period(&self) -> f64 {
        0.5 / self.freq
    }

    /// The footstep model these parameters imply: `d_s` and the separation clamp.
    pub fn geometry(&self) -> FootstepGeometry {
        FootstepGeometry {
            foot_distance: self.foot_distance,
            limits: self.step_limits,
            min_foot_separation: Some(self.min_foot_separation),
        }
    }

    /// Checks every parameter; the first invalid one is reported.
    pub fn validate(&self) -> Result<(), ParamError> {
        let p = self;
        check("freq", p.freq, p.freq > 0.0, "a finite number > 0")?;
        check(
            "double_support_ratio",
            p.double_support_ratio,
            (0.0..1.0).contains(&p.double_support_ratio),
            "in [0, 1)",
        )?;
        check(
            "foot_distance",
            p.foot_distance,
            p.foot_distance > 0.0,
            "> 0",
        )?;
        check("foot_rise", p.foot_rise, p.foot_rise >= 0.0, ">= 0")?;
        check(
            "foot_put_down_phase",
            p.foot_put_down_phase,
            p.foot_put_down_phase > 0.0 && p.foot_put_down_phase <= 1.0,
            "in (0, 1]",
        )?;
        check(
            "foot_apex_phase",
            p.foot_apex_phase,
            p.foot_apex_phase > 0.0 && p.foot_apex_phase < p.foot_put_down_phase,
            "in (0, foot_put_down_phase)",
        )?;
        let half_pause = 0.5 * p.foot_z_pause;
        check(
            "foot_z_pause",
            p.foot_z_pause,
            p.foot_z_pause >= 0.0
                && p.foot_apex_phase - half_pause > 0.0
                && p.foot_apex_phase + half_pause < p.foot_put_down_phase,
            ">= 0 and keep the apex pause inside (0, foot_put_down_phase)",
        )?;
        check(
            "foot_overshoot_phase",
            p.foot_overshoot_phase,
            p.foot_overshoot_phase > 0.0 && p.foot_overshoot_phase <= 1.0,
            "in (0, 1]",
        )?;
        check(
            "foot_overshoot_ratio",
            p.foot_overshoot_ratio,
            p.foot_overshoot_ratio >= 0.0,
            ">= 0",
        )?;
        check("trunk_height", p.trunk_height, p.trunk_height > 0.0, "> 0")?;
        check(
            "trunk_phase",
            p.trunk_phase,
            (-0.5..=0.5).contains(&p.trunk_phase),
            "in [-0.5, 0.5]",
        )?;
        check(
            "first_step_trunk_phase",
            p.first_step_trunk_phase,
            (-0.5..=0.5).contains(&p.first_step_trunk_phase),
            "in [-0.5, 0.5]",
        )?;
        check(
            "trunk_pause",
            p.trunk_pause,
            (0.0..1.0).contains(&p.trunk_pause),
            "in [0, 1)",
        )?;
        check(
            "min_foot_separation",
            p.min_foot_separation,
            p.min_foot_separation >= 0.0 && p.min_foot_separation <= p.foot_distance,
            "in [0, foot_distance]",
        )?;
        for (field, value) in [
            ("step_limits.x", p.step_limits.x),
            ("step_limits.y", p.step_limits.y),
            ("step_limits.theta", p.step_limits.theta),
        ] {
            check(field, value, value > 0.0, "> 0")?;
        }
        for (field, value) in [
            ("x_speed_multiplier", p.x_speed_multiplier),
            ("y_speed_multiplier", p.y_speed_multiplier),
            ("yaw_speed_multiplier", p.yaw_speed_multiplier),
        ] {
            check(field, value, value >= 0.0, ">= 0")?;
        }
        for (field, value) in [
            ("foot_put_down_z_offset", p.foot_put_down_z_offset),
            ("foot_put_down_roll_offset", p.foot_put_down_roll_offset),
            ("trunk_pitch", p.trunk_pitch),
            ("trunk_pitch_p_coef_forward", p.trunk_pitch_p_coef_forward),
            ("trunk_pitch_p_coef_turn", p.trunk_pitch_p_coef_turn),
            ("trunk_swing", p.trunk_swing),
            ("trunk_x_offset", p.trunk_x_offset),
            ("trunk_y_offset", p.trunk_y_offset),
            (
                "trunk_x_offset_p_coef_forward",
                p.trunk_x_offset_p_coef_forward,
            ),
            ("trunk_x_offset_p_coef_turn", p.trunk_x_offset_p_coef_turn),
            ("trunk_z_movement", p.trunk_z_movement),
            ("first_step_swing_factor", p.first_step_swing_factor),
        ] {
            check(field, value, true, "a finite number")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_2022_simulator_set_and_valid() {
        let p = WalkParams::default();
        assert_eq!(p.validate(), Ok(()));
        // Period and half period as in the thesis' tables (NOTES-bitbots: 0.5093 s, 0.2547 s).
        assert!((1.0 / p.freq - 0.5093).abs() < 1e-4);
        assert!((p.half_period() - 0.25467).abs() < 1e-5);
        assert_eq!(p.foot_distance, 0.1799);
        assert_eq!(p.geometry().min_foot_separation, Some(0.12));
    }

    #[test]
    fn invalid_values_name_the_field_value_and_range() {
        type Case = (fn(&mut WalkParams), &'static str);
        let cases: [Case; 6] = [
            (|p| p.freq = 0.0, "freq"),
            (|p| p.double_support_ratio = 1.0, "double_support_ratio"),
            (|p| p.double_support_ratio = -0.1, "double_support_ratio"),
            (|p| p.trunk_height = f64::NAN, "trunk_height"),
            (|p| p.foot_apex_phase = 1.0, "foot_apex_phase"),
            (|p| p.min_foot_separation = 0.5, "min_foot_separation"),
        ];
        for (set, field) in cases {
            let mut p = WalkParams::default();
            set(&mut p);
            let err = p.validate().unwrap_err();
            assert_eq!(err.field, field);
            let msg = err.to_string();
            assert!(msg.contains(field) && msg.contains("must be"), "{msg}");
        }
        let p = WalkParams {
            freq: -2.0,
            ..WalkParams::default()
        };
        assert_eq!(
            p.validate().unwrap_err().to_string(),
            "walking parameter `freq` = -2 is invalid: it must be a finite number > 0"
        );
    }

    #[test]
    fn config_round_trips_and_fills_missing_fields_with_defaults() {
        let p: WalkParams = serde_json::from_str(r#"{"freq": 1.1, "trunk_swing": 0.25}"#).unwrap();
        assert_eq!(p.freq, 1.1);
        assert_eq!(p.trunk_swing, 0.25);
        assert_eq!(p.foot_rise, WalkParams::default().foot_rise);
        let back: WalkParams = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
        let unknown = serde_json::from_str::<WalkParams>(r#"{"frequency": 1.0}"#);
        assert!(unknown.unwrap_err().to_string().contains("frequency"));
    }
}
