//! One control tick of walking: the engine's plan turned into joint targets by the leg IK.

use crate::engine::{EngineError, WalkEngine, WalkOutput};
use crate::footstep::Foot;
use crate::kinematics::{IkError, IkSolution, LegKinematics};
use crate::params::WalkParams;
use thiserror::Error;

/// Why a tick failed.
#[derive(Debug, Error, PartialEq)]
pub enum WalkError {
    /// The engine refused the update.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The IK refused a target.
    #[error(transparent)]
    Ik(#[from] IkError),
}

/// The result of one control tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkTick {
    /// The engine's plan: foot and trunk poses, phase, support foot.
    pub plan: WalkOutput,
    /// The 12 leg joint targets [rad] in the order of [`crate::kinematics::LEG_JOINT_NAMES`].
    pub leg_joints: [f64; 12],
    /// The left leg's IK result (joints, error, whether clamped).
    pub left: IkSolution,
    /// The right leg's IK result.
    pub right: IkSolution,
}

/// The walking engine with the Wolfgang-OP's leg kinematics: what a controller runs each tick.
#[derive(Clone, Debug)]
pub struct Walker {
    /// The walking engine; command it directly (footsteps, velocity, stop).
    pub engine: WalkEngine,
    left: LegKinematics,
    right: LegKinematics,
}

impl Walker {
    /// A standing robot walking with `params`.
    pub fn new(params: WalkParams) -> Result<Self, EngineError> {
        Ok(Walker {
            engine: WalkEngine::new(params)?,
            left: LegKinematics::new(Foot::Left),
            right: LegKinematics::new(Foot::Right),
        })
    }

    /// Advances the engine by `dt` seconds and solves both legs' IK for the new plan.
    pub fn tick(&mut self, dt: f64) -> Result<WalkTick, WalkError> {
        let plan = self.engine.update(dt)?;
        let left = self.left.inverse(&plan.foot_in_trunk(Foot::Left))?;
        let right = self.right.inverse(&plan.foot_in_trunk(Foot::Right))?;
        let mut leg_joints = [0.0; 12];
        leg_joints[..6].copy_from_slice(&left.joints);
        leg_joints[6..].copy_from_slice(&right.joints);
        Ok(WalkTick {
            plan,
            leg_joints,
            left,
            right,
        })
    }
}
