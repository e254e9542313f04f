//! A commanded walk on the simulated robot (`cli walk --physics`): `walk::record` drives the
//! walking engine, and every tick of it moves the rapier robot, standing at the origin on
//! empty ground; the record holds the planned and the simulated trunk and feet and each
//! landing, so [`walk::record::WalkRecord::gaps`] gives the footstep gap per step.

use super::robot::{RobotError, SimRobot, feet_of};
use physics::{Scene, WorldConfig};
use walk::record::{BodySample, SimulatedTick, WalkCommand, WalkRecord, record};
use walk::{Pose2, WalkParams};

/// Walks `command` with `params` on the robot of `config`, one engine tick per physics step;
/// the walk stops early if the robot falls.
pub fn simulate(
    config: WorldConfig,
    params: WalkParams,
    command: &WalkCommand,
) -> Result<WalkRecord, RobotError> {
    let dt = config.dt;
    let mut robot = SimRobot::new(config, params)?;
    robot.reset(&Pose2::default(), &Scene::default())?;
    let mut ticks = 0u32;
    record(params, command, dt, |tick| {
        let report = robot.apply(tick)?;
        ticks += 1;
        let s = robot.world().sensors();
        let feet = feet_of(&s);
        Ok(Some(SimulatedTick {
            body: BodySample {
                t: f64::from(ticks) * dt,
                trunk: s.base_pose.translation.vector,
                left: s.sole_poses[0].translation.vector,
                right: s.sole_poses[1].translation.vector,
            },
            feet: [feet.left, feet.right],
            fell: report.fell || report.blew_up,
        }))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use walk::Footstep;

    #[test]
    fn moderate_footsteps_land_close_to_the_plan_on_the_simulated_robot() {
        let step = |x, y, theta| Footstep { x, y, theta };
        let command = WalkCommand::Footsteps(vec![
            step(0.05, 0.0, 0.0),
            step(0.05, 0.0, 0.0),
            step(0.05, 0.02, 0.1),
            step(0.05, 0.0, 0.1),
            step(0.0, 0.0, 0.0),
            step(0.0, 0.0, 0.0),
        ]);
        let record = simulate(WorldConfig::default(), WalkParams::default(), &command).unwrap();
        assert_eq!(record.fell_at, None);
        assert_eq!(record.simulated.len(), record.planned.len());
        let gaps = record.gaps();
        assert!(gaps.len() >= 6, "{gaps:?}");
        // Measured at the default physics: 7 landings, position errors up to 2.5 cm, yaw
        // errors up to 0.053 rad; the bounds leave about a quarter on top.
        for g in &gaps {
            assert!(
                g.forward.hypot(g.lateral) < 0.032 && g.yaw.abs() < 0.07,
                "{gaps:?}"
            );
        }
    }
}
