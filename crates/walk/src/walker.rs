//! One control tick of walking: the engine's plan turned into joint targets by the leg IK.

use crate::engine::{EngineError, WalkEngine, WalkOutput};
use crate::footstep::Foot;
use crate::kinematics::{
    IkError, IkSolution, LEG_JOINT_NAMES, LegKinematics, UPPER_BODY_WALKING_POSE,
};
use crate::params::WalkParams;
use serde::{Deserialize, Serialize};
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

impl WalkTick {
    /// All 20 joint targets by URDF joint name [rad]: the 12 leg joints, then the arms and the
    /// head in their walking pose.
    pub fn joint_targets(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        LEG_JOINT_NAMES
            .into_iter()
            .zip(self.leg_joints)
            .chain(UPPER_BODY_WALKING_POSE)
    }
}

/// The walking engine with the Wolfgang-OP's leg kinematics: what a controller runs each tick.
///
/// Serialisable (serde): only the engine is written; the legs' kinematics are constants and
/// are rebuilt on reading.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Walker {
    /// The walking engine; command it directly (footsteps, velocity, stop).
    pub engine: WalkEngine,
    #[serde(skip, default = "left_leg")]
    left: LegKinematics,
    #[serde(skip, default = "right_leg")]
    right: LegKinematics,
}

fn left_leg() -> LegKinematics {
    LegKinematics::new(Foot::Left)
}

fn right_leg() -> LegKinematics {
    LegKinematics::new(Foot::Right)
}

impl Walker {
    /// A standing robot walking with `params`.
    pub fn new(params: WalkParams) -> Result<Self, EngineError> {
        Ok(Walker {
            engine: WalkEngine::new(params)?,
            left: left_leg(),
            right: right_leg(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::footstep::Footstep;
    use crate::velocity::Velocity;
    use std::collections::HashSet;

    #[test]
    fn a_tick_names_all_twenty_joints_and_solves_the_planned_poses() {
        let mut walker = Walker::new(WalkParams::default()).unwrap();
        walker
            .engine
            .set_velocity(Velocity::new(0.1, 0.0, 0.2))
            .unwrap();
        let legs = [
            LegKinematics::new(Foot::Left),
            LegKinematics::new(Foot::Right),
        ];
        for _ in 0..300 {
            let tick = walker.tick(0.002).unwrap();
            let targets: Vec<_> = tick.joint_targets().collect();
            assert_eq!(targets.len(), 20);
            let names: HashSet<_> = targets.iter().map(|(n, _)| *n).collect();
            assert_eq!(names.len(), 20, "joint names are distinct");
            assert_eq!(
                &targets[..12].iter().map(|t| t.1).collect::<Vec<_>>(),
                &tick.leg_joints
            );
            assert_eq!(&targets[12..], &UPPER_BODY_WALKING_POSE);
            // Each leg's joints put its sole where the plan wants it, seen from the trunk.
            for (leg, q) in legs
                .iter()
                .zip([&tick.leg_joints[..6], &tick.leg_joints[6..]])
            {
                let q: [f64; 6] = q.try_into().unwrap();
                let want = tick.plan.foot_in_trunk(leg.foot());
                let got = leg.forward(&q);
                assert!((got.translation.vector - want.translation.vector).norm() < 1e-9);
                assert!(got.rotation.angle_to(&want.rotation) < 1e-9);
            }
        }
    }

    #[test]
    fn a_deserialised_walker_continues_bit_for_bit() {
        let mut walker = Walker::new(WalkParams::default()).unwrap();
        let steps = [
            (
                Foot::Left,
                Footstep {
                    x: 0.05,
                    y: 0.01,
                    theta: 0.1,
                },
            ),
            (
                Foot::Right,
                Footstep {
                    x: 0.04,
                    y: -0.02,
                    theta: -0.05,
                },
            ),
            (
                Foot::Left,
                Footstep {
                    x: 0.06,
                    y: 0.0,
                    theta: 0.2,
                },
            ),
            (
                Foot::Right,
                Footstep {
                    x: 0.03,
                    y: 0.01,
                    theta: 0.0,
                },
            ),
        ];
        for (foot, step) in steps {
            walker.engine.push_footstep(foot, step).unwrap();
        }
        // Mid-step, with footsteps still queued.
        for _ in 0..137 {
            walker.tick(0.008).unwrap();
        }
        let json = serde_json::to_string(&walker).unwrap();
        let mut copy: Walker = serde_json::from_str(&json).unwrap();
        assert_eq!(copy.engine, walker.engine);
        let mut states = HashSet::new();
        for _ in 0..300 {
            let (a, b) = (walker.tick(0.008).unwrap(), copy.tick(0.008).unwrap());
            assert_eq!(a, b);
            states.insert(a.plan.state);
        }
        // The rest of the queue was walked and the engine stopped: all of it was restored.
        assert!(states.contains(&crate::WalkState::Walking), "{states:?}");
        assert_eq!(walker.engine.state(), crate::WalkState::Idle);
    }
}
