//! One footstep3d episode filmed: the simulated robot's link boxes at a fixed interval of
//! simulated time, each frame tagged with the environment step it belongs to, for animations
//! and 3D views (`cli render --env footstep3d --out ep.gif`).

use super::Controller;
use super::trace::{Trace, trace_with};
use crate::api::EnvError;
use crate::config::{EnvConfig, EnvName};
use crate::footstep::{Scenario, ScenarioSet};
use crate::footstep3d::Footstep3d;
use crate::footstep3d::robot::RobotFrame;

/// The longest frame interval a film takes [s]; a person follows 5 frames per second.
pub const MAX_FRAME_INTERVAL: f64 = 0.2;

/// A filmed episode.
#[derive(Clone, Debug)]
pub struct Film {
    /// The scenario (start, goal, obstacles, ball).
    pub scenario: Scenario,
    /// Feet and poses after every step, and the outcome.
    pub trace: Trace,
    /// The robot every [`Self::frame_interval`] seconds, from the reset to the last tick.
    pub frames: Vec<RobotFrame>,
    /// Simulated time between frames [s]: a whole number of physics steps.
    pub frame_interval: f64,
    /// Per frame, the environment step (1-based) during which it was taken; 0 for the frame
    /// at the reset.
    pub frame_steps: Vec<u32>,
}

/// Runs scenario `index` of `set` in footstep3d built from `config` with `controller` (seeded
/// as [`super::trace::trace_episode`] seeds it) and takes a frame every `frame_interval`
/// seconds, rounded to whole physics steps. Refuses another environment or an interval
/// outside (0, [`MAX_FRAME_INTERVAL`]].
pub fn film_episode(
    config: &EnvConfig,
    set: &ScenarioSet,
    index: usize,
    seed: u64,
    controller: &mut dyn Controller,
    frame_interval: f64,
) -> Result<Film, EnvError> {
    if config.name != EnvName::Footstep3d {
        return Err(EnvError::Config(format!(
            "only footstep3d episodes can be filmed, not {}",
            config.name.as_str()
        )));
    }
    if !(frame_interval > 0.0 && frame_interval <= MAX_FRAME_INTERVAL) {
        return Err(EnvError::Config(format!(
            "frame interval {frame_interval} s: must be in (0, {MAX_FRAME_INTERVAL}]"
        )));
    }
    config.validate()?;
    let mut env = Footstep3d::new(config.footstep3d_config())?;
    let dt = env.robot().world().config().dt;
    let every = ((frame_interval / dt).round() as u64).max(1);
    env.record_frames(Some(every));
    let mut step_ends = Vec::new();
    let trace = trace_with(&mut env, set, index, seed, controller, |env| {
        step_ends.push(env.frames().len());
    })?;
    let frames = env.frames().to_vec();
    // Frame i > 0 was taken during the step after the last one that ended at or before it.
    let frame_steps = (0..frames.len())
        .map(|i| match i {
            0 => 0,
            _ => 1 + step_ends.partition_point(|&end| end <= i) as u32,
        })
        .collect();
    Ok(Film {
        scenario: set.scenarios[index].clone(),
        trace,
        frames,
        frame_interval: every as f64 * dt,
        frame_steps,
    })
}
