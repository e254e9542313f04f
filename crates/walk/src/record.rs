//! A walk recorded tick by tick: the engine driven through a list of footsteps or a velocity
//! ([`WalkCommand`]), its planned trunk and feet at every tick, and where each flying foot
//! was planned to land. A caller that also simulates the robot adds what the simulation did
//! (see `env::footstep3d::walking`); [`WalkRecord::gaps`] then compares each landing with the
//! plan. This is the data behind `cli walk`.

use crate::footstep::{Foot, Footstep};
use crate::pose::Pose2;
use crate::velocity::Velocity;
use crate::walker::{WalkError, WalkTick, Walker};
use crate::{WalkParams, WalkState};
use nalgebra::{Isometry3, Vector3};
use std::str::FromStr;

/// What the engine is told to do.
#[derive(Clone, Debug, PartialEq)]
pub enum WalkCommand {
    /// Footsteps for alternating feet, the left foot first (spec §1: offsets from the resting
    /// pose in the support foot's frame); the robot stops when they are done.
    Footsteps(Vec<Footstep>),
    /// Walk at a velocity (robot frame) for `seconds`, then stop.
    Velocity {
        /// The commanded velocity.
        velocity: Velocity,
        /// How long to walk before stopping [s].
        seconds: f64,
    },
}

/// Parses `x,y,θ;x,y,θ;…` (metres, radians; footsteps of alternating feet, left first).
impl FromStr for WalkCommand {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let steps = text
            .split(';')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .enumerate()
            .map(|(k, s)| {
                let [x, y, theta] = parse_triple(s).map_err(|e| format!("footstep {k}: {e}"))?;
                Ok(Footstep { x, y, theta })
            })
            .collect::<Result<Vec<_>, String>>()?;
        if steps.is_empty() {
            return Err("no footstep: give x,y,θ;x,y,θ;…".into());
        }
        Ok(WalkCommand::Footsteps(steps))
    }
}

impl WalkCommand {
    /// The velocity command `vx,vy,ω` (m/s, m/s, rad/s) for `seconds`.
    pub fn velocity(text: &str, seconds: f64) -> Result<Self, String> {
        let [x, y, yaw] = parse_triple(text)?;
        if !(seconds.is_finite() && seconds > 0.0) {
            return Err(format!("{seconds} s: the walk must last a positive time"));
        }
        Ok(WalkCommand::Velocity {
            velocity: Velocity::new(x, y, yaw),
            seconds,
        })
    }
}

/// Three finite numbers separated by commas.
fn parse_triple(text: &str) -> Result<[f64; 3], String> {
    let values = text
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{:?} is not a finite number", v.trim()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    values
        .try_into()
        .map_err(|v: Vec<f64>| format!("{text:?}: {} values, expected 3 (x,y,θ)", v.len()))
}

/// Positions of the trunk and both soles at one instant, in the world frame [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodySample {
    /// Time since the start [s].
    pub t: f64,
    /// The trunk (torso frame origin).
    pub trunk: Vector3<f64>,
    /// The left sole.
    pub left: Vector3<f64>,
    /// The right sole.
    pub right: Vector3<f64>,
}

/// One flying foot landing: where the plan put it and its support foot, and where the
/// simulation had them at the same tick (if simulated).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landing {
    /// The foot that landed.
    pub foot: Foot,
    /// When [s].
    pub t: f64,
    /// The planned landed foot and support foot (ground projections).
    pub planned: [Pose2; 2],
    /// The simulated landed foot and support foot.
    pub simulated: Option<[Pose2; 2]>,
}

/// The error of one simulated landing against the plan, the plan's step placed on the
/// simulated support foot (so errors do not add up from step to step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepGap {
    /// The foot.
    pub foot: Foot,
    /// Along the predicted foot's forward axis [m].
    pub forward: f64,
    /// Along its left axis [m].
    pub lateral: f64,
    /// Landed − predicted yaw [rad].
    pub yaw: f64,
}

/// What the simulation reports for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulatedTick {
    /// Trunk and soles.
    pub body: BodySample,
    /// The soles' ground projections (left, right).
    pub feet: [Pose2; 2],
    /// The robot fell (the walk stops).
    pub fell: bool,
}

/// A recorded walk.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WalkRecord {
    /// The plan at every tick.
    pub planned: Vec<BodySample>,
    /// The simulation at every tick (empty if not simulated).
    pub simulated: Vec<BodySample>,
    /// Every landing, in order.
    pub landings: Vec<Landing>,
    /// When the simulated robot fell, if it did [s].
    pub fell_at: Option<f64>,
}

impl WalkRecord {
    /// Each simulated landing's error against the plan (none without a simulation).
    pub fn gaps(&self) -> Vec<StepGap> {
        self.landings
            .iter()
            .filter_map(|l| {
                let [sim_foot, sim_support] = l.simulated?;
                let [plan_foot, plan_support] = l.planned;
                let predicted = sim_support.compose(&plan_support.to_local(&plan_foot));
                let e = predicted.to_local(&sim_foot);
                Some(StepGap {
                    foot: l.foot,
                    forward: e.x,
                    lateral: e.y,
                    yaw: e.theta,
                })
            })
            .collect()
    }
}

/// The longest a walk may take after its command is done before it counts as not stopping [s].
const STOP_MARGIN: f64 = 5.0;

/// The ground projection of a pose (x, y and the heading of its x axis).
fn ground(pose: &Isometry3<f64>) -> Pose2 {
    let axis = pose.rotation * Vector3::x();
    Pose2::new(pose.translation.x, pose.translation.y, axis.y.atan2(axis.x))
}

/// Walks `command` with `params` at control period `dt`, tick by tick until the robot stands
/// again (or falls): every tick `simulate` gets the walker's output and returns what a
/// simulation made of it (`None`: plan only).
pub fn record<E: From<WalkError>>(
    params: WalkParams,
    command: &WalkCommand,
    dt: f64,
    mut simulate: impl FnMut(&WalkTick) -> Result<Option<SimulatedTick>, E>,
) -> Result<WalkRecord, E> {
    let mut walker = Walker::new(params).map_err(WalkError::from)?;
    let duration = match command {
        WalkCommand::Footsteps(steps) => {
            for (k, step) in steps.iter().enumerate() {
                let foot = if k % 2 == 0 { Foot::Left } else { Foot::Right };
                walker
                    .engine
                    .push_footstep(foot, *step)
                    .map_err(WalkError::from)?;
            }
            (steps.len() + 2) as f64 * params.half_period()
        }
        WalkCommand::Velocity { velocity, seconds } => {
            walker
                .engine
                .set_velocity(*velocity)
                .map_err(WalkError::from)?;
            *seconds
        }
    };
    let mut record = WalkRecord::default();
    let (mut last_support, mut last_state) = (None, None);
    let mut stopped = false;
    for k in 1.. {
        let t = k as f64 * dt;
        if !stopped && t > duration && matches!(command, WalkCommand::Velocity { .. }) {
            walker.engine.stop();
            stopped = true;
        }
        let tick = walker.tick(dt)?;
        let plan = &tick.plan;
        if plan.state == WalkState::Idle {
            // Standing again: the engine's output no longer describes a step.
            break;
        }
        let [left, right] = [Foot::Left, Foot::Right].map(|f| plan.foot_in_world(f));
        record.planned.push(BodySample {
            t,
            trunk: plan.trunk_in_world().translation.vector,
            left: left.translation.vector,
            right: right.translation.vector,
        });
        let sim = simulate(&tick)?;
        if let Some(s) = sim {
            record.simulated.push(s.body);
        }
        let stepped = matches!(
            last_state,
            Some(WalkState::StartStep | WalkState::Walking | WalkState::StopStep)
        );
        if stepped && last_support.is_some_and(|s| s != plan.support) {
            // The flying foot has landed and supports; the other one flies next.
            let landed = plan.support;
            let pick = |[l, r]: [Pose2; 2], f: Foot| if f == Foot::Left { l } else { r };
            let planned = [ground(&left), ground(&right)];
            record.landings.push(Landing {
                foot: landed,
                t,
                planned: [pick(planned, landed), pick(planned, landed.other())],
                simulated: sim.map(|s| [pick(s.feet, landed), pick(s.feet, landed.other())]),
            });
        }
        last_support = Some(plan.support);
        last_state = Some(plan.state);
        if sim.is_some_and(|s| s.fell) {
            record.fell_at = Some(t);
            break;
        }
        if t > duration + STOP_MARGIN {
            break;
        }
    }
    Ok(record)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footstep_lists_parse_and_bad_ones_name_the_problem() {
        let c: WalkCommand = "0.05,0,0; 0.05,0,0.1;".parse().unwrap();
        assert_eq!(
            c,
            WalkCommand::Footsteps(vec![
                Footstep {
                    x: 0.05,
                    y: 0.0,
                    theta: 0.0
                },
                Footstep {
                    x: 0.05,
                    y: 0.0,
                    theta: 0.1
                },
            ])
        );
        let err = "0.05,0,0;0.1,x,0".parse::<WalkCommand>().unwrap_err();
        assert!(err.contains("footstep 1") && err.contains("\"x\""), "{err}");
        assert!(
            "0.1,0"
                .parse::<WalkCommand>()
                .unwrap_err()
                .contains("2 values")
        );
        assert!(
            "".parse::<WalkCommand>()
                .unwrap_err()
                .contains("no footstep")
        );
        assert!("nan,0,0".parse::<WalkCommand>().is_err());
        assert!(WalkCommand::velocity("0.1,0,0", 0.0).is_err());
        assert!(WalkCommand::velocity("0.1,0,inf", 3.0).is_err());
    }

    #[test]
    fn a_planned_walk_lands_every_footstep_where_the_footstep_model_puts_it() {
        let params = WalkParams::default();
        let steps = vec![
            Footstep {
                x: 0.06,
                y: 0.0,
                theta: 0.1,
            },
            Footstep {
                x: 0.06,
                y: -0.02,
                theta: 0.1,
            },
            Footstep {
                x: 0.04,
                y: 0.0,
                theta: 0.0,
            },
        ];
        let command = WalkCommand::Footsteps(steps.clone());
        let record = record(params, &command, 0.008, |_| Ok::<_, WalkError>(None)).unwrap();
        // One landing per footstep (the stop step lands the last foot beside the other).
        assert!(
            record.landings.len() >= steps.len(),
            "{:?}",
            record.landings
        );
        let geometry = *crate::WalkEngine::new(params).unwrap().geometry();
        for (landing, step) in record.landings.iter().zip(&steps) {
            let [foot, support] = landing.planned;
            let expected = geometry.place(&support, landing.foot, step);
            assert!(
                foot.distance(&expected) < 1e-6
                    && crate::wrap_angle(foot.theta - expected.theta).abs() < 1e-6,
                "{foot:?} vs {expected:?}"
            );
        }
        assert!(record.simulated.is_empty() && record.gaps().is_empty());
        // The walk ends standing, in well under the stop margin.
        let end = record.planned.last().unwrap().t;
        assert!(end < 3.0 * params.half_period() * 4.0, "{end}");
    }

    #[test]
    fn a_velocity_walk_moves_the_trunk_forward_and_stops() {
        let command = WalkCommand::velocity("0.1,0,0", 2.0).unwrap();
        let record = record(WalkParams::default(), &command, 0.008, |_| {
            Ok::<_, WalkError>(None)
        })
        .unwrap();
        let (first, last) = (record.planned[0], *record.planned.last().unwrap());
        assert!(last.trunk.x - first.trunk.x > 0.1, "{last:?}");
        assert!(last.t < 2.0 + STOP_MARGIN);
        assert!(record.landings.len() >= 4);
    }
}
