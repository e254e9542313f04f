//! The simulated robot that walks a double step: the walking engine in footstep mode, its leg
//! IK, and the rapier Wolfgang-OP, ticked together at the physics time step.
//!
//! Engine and physics share one clock: every physics step of `dt` advances the engine by the
//! same `dt` first and sends the new joint targets. A double step ends at the last tick that
//! does not pass the end of its second single step, so the engine is still inside that step
//! (at most one `dt` before its end) when the next double step's footsteps are queued: it never
//! runs dry and starts stopping between two environment steps.

use super::randomisation::Push;
use nalgebra::{UnitQuaternion, Vector2};
use physics::{
    FusedAngles, JOINT_NAMES, LinkBox, NUM_JOINTS, PhysicsError, Scene, StepOutcome, World,
};
use physics::{Sensors, WorldConfig, WorldSnapshot};
use serde::{Deserialize, Serialize};
use walk::{Feet, Foot, Footstep, Pose2, WalkError, WalkParams, WalkTick, Walker};

/// Fused roll or pitch beyond this ends an episode as a fall [rad] (thesis §5.1.2, spec §2).
///
/// 0.8 rad (46°): walking never comes near it (the trunk walks pitched forward by 0.106 rad; in
/// the walking tests the fused angles stay within about ±0.3 rad), and with an open-loop engine
/// and no fall recovery a torso tilted this far does not come back.
pub const FALL_THRESHOLD: f64 = 0.8;

/// Why the simulated robot could not take a step.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// The physics refused a configuration or a scene.
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    /// The walking engine or its IK refused a command.
    #[error(transparent)]
    Walk(#[from] WalkError),
    /// A saved robot that does not fit this one.
    #[error("cannot restore the robot: {0}")]
    State(String),
}

/// How a double step went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DoubleStepReport {
    /// The fused roll or pitch crossed [`FALL_THRESHOLD`] (the step stopped there).
    pub fell: bool,
    /// The simulation blew up numerically (non-finite or runaway state; the step stopped).
    pub blew_up: bool,
    /// The largest |fused roll| and |fused pitch| seen during the step [rad].
    pub max_tilt: [f64; 2],
    /// Physics steps taken.
    pub ticks: u32,
    /// Physics steps during which a push acted.
    pub pushed_ticks: u32,
    /// Physics steps after which a robot part touched an obstacle
    /// ([`physics::World::robot_touches_obstacle`]).
    pub touched_ticks: u32,
}

/// How one control tick went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickReport {
    /// The torso's fused angles after the tick.
    pub fused: FusedAngles,
    /// The torso tilted past [`FALL_THRESHOLD`].
    pub fell: bool,
    /// The simulation blew up (its state is lost).
    pub blew_up: bool,
}

/// Everything a [`SimRobot`] continues from: the physics world's snapshot, the walking engine
/// mid-step and the step clock ([`SimRobot::save`], [`SimRobot::restore`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SimRobotState {
    world: WorldSnapshot,
    params: WalkParams,
    walker: Walker,
    ticks: u64,
    step_end: f64,
    fallen: bool,
}

impl SimRobotState {
    /// The configuration of the saved physics world.
    pub fn world_config(&self) -> &WorldConfig {
        self.world.config()
    }

    /// The saved physics world.
    pub fn world(&self) -> &WorldSnapshot {
        &self.world
    }
}

/// The simulated robot at one instant of a recording ([`SimRobot::record`]), for animations.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotFrame {
    /// Physics steps since the reset.
    pub tick: u64,
    /// Simulated time since the reset [s].
    pub time: f64,
    /// Every link's collision box in the world, the torso first.
    pub boxes: Vec<LinkBox>,
    /// The ball's centre, if the scene has one.
    pub ball: Option<nalgebra::Vector3<f64>>,
}

/// Frames taken every `every` physics steps.
struct Recording {
    every: u64,
    frames: Vec<RobotFrame>,
}

/// The walking engine driving the simulated robot.
pub struct SimRobot {
    world: World,
    params: WalkParams,
    walker: Walker,
    /// Where each of the walker's 20 joint targets goes in the physics' joint order.
    joint_map: [usize; NUM_JOINTS],
    /// Physics steps since the reset.
    ticks: u64,
    /// Engine time at which the current double step ends [s].
    step_end: f64,
    fallen: bool,
    recording: Option<Recording>,
}

/// The ground projection (x, y, yaw) of a pose; yaw is the fused yaw, which is well defined
/// however the body is tilted.
fn project(translation: &nalgebra::Vector3<f64>, rotation: &UnitQuaternion<f64>) -> Pose2 {
    Pose2::new(
        translation.x,
        translation.y,
        FusedAngles::from_orientation(rotation).yaw,
    )
}

impl SimRobot {
    /// A robot standing at the origin in an empty world.
    pub fn new(config: WorldConfig, params: WalkParams) -> Result<Self, RobotError> {
        let world = World::new(config)?;
        let walker = Walker::new(params).map_err(WalkError::from)?;
        let mut joint_map = [0; NUM_JOINTS];
        let tick = walker.clone().tick(0.0)?;
        for (slot, (name, _)) in joint_map.iter_mut().zip(tick.joint_targets()) {
            *slot = JOINT_NAMES
                .iter()
                .position(|n| *n == name)
                .ok_or_else(|| PhysicsError::UnknownJoint(name.to_string()))?;
        }
        Ok(SimRobot {
            world,
            params,
            walker,
            joint_map,
            ticks: 0,
            step_end: 0.0,
            fallen: false,
            recording: None,
        })
    }

    /// Records a [`RobotFrame`] every `every` physics steps (and at every reset) from now on,
    /// or stops recording with `None`; the frames so far are dropped either way. Recording
    /// changes nothing in the simulation.
    pub fn record(&mut self, every: Option<u64>) {
        self.recording = every.map(|every| Recording {
            every: every.max(1),
            frames: Vec::new(),
        });
        self.take_frame();
    }

    /// The frames recorded since the last reset (empty when not recording).
    pub fn frames(&self) -> &[RobotFrame] {
        self.recording.as_ref().map_or(&[], |r| &r.frames)
    }

    /// Appends the current state to the recording if one is due.
    fn take_frame(&mut self) {
        if let Some(recording) = &mut self.recording
            && self.ticks.is_multiple_of(recording.every)
        {
            recording.frames.push(RobotFrame {
                tick: self.ticks,
                time: self.ticks as f64 * self.world.config().dt,
                boxes: self.world.link_boxes(),
                ball: self.world.ball_position(),
            });
        }
    }

    /// Puts the robot standing at `start` (its torso above the position, heading `θ`) in
    /// `scene`, the engine standing. The rapier world is rebuilt; the robot model is reused.
    pub fn reset(&mut self, start: &Pose2, scene: &Scene) -> Result<(), RobotError> {
        self.world
            .reset(Vector2::new(start.x, start.y), start.theta, scene)?;
        self.walker = Walker::new(self.params).map_err(WalkError::from)?;
        self.ticks = 0;
        self.step_end = 0.0;
        self.fallen = false;
        if let Some(recording) = &mut self.recording {
            recording.frames.clear();
        }
        self.take_frame();
        Ok(())
    }

    /// The complete state of the robot, its surroundings and its engine, for [`Self::restore`].
    pub fn save(&self) -> Result<SimRobotState, RobotError> {
        Ok(SimRobotState {
            world: self.world.snapshot()?,
            params: self.params,
            walker: self.walker.clone(),
            ticks: self.ticks,
            step_end: self.step_end,
            fallen: self.fallen,
        })
    }

    /// Continues from a [`Self::save`] of a robot with the same world configuration and walking
    /// parameters (the robot model is reused): walking on gives exactly what the saved robot
    /// would have. Fails, changing nothing, if the configuration or parameters differ.
    pub fn restore(&mut self, state: &SimRobotState) -> Result<(), RobotError> {
        if state.params != self.params || state.walker.engine.params() != &self.params {
            return Err(RobotError::State(format!(
                "it was saved walking with other parameters: saved {:?}, this robot {:?}",
                state.params, self.params
            )));
        }
        self.world.restore(&state.world)?;
        self.walker = state.walker.clone();
        self.ticks = state.ticks;
        self.step_end = state.step_end;
        self.fallen = state.fallen;
        Ok(())
    }

    /// The physics world (sensors, ball, configuration).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Mutable access to the physics world, e.g. to push the robot.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// The walking engine's parameters.
    pub fn params(&self) -> &WalkParams {
        &self.params
    }

    /// Whether the robot has fallen since the reset.
    pub fn fallen(&self) -> bool {
        self.fallen
    }

    /// Walks one double step: the left foot takes `left`, then the right foot takes `right`
    /// (spec §1 footsteps). The first double step after a reset also holds the engine's start
    /// movement (half a period shifting the trunk over the right foot). Stops early when the
    /// robot falls.
    ///
    /// A `push` acts on the torso from its phase of the double step on, as a constant force
    /// over its duration (at least one physics step; cut short where the double step ends).
    pub fn double_step(
        &mut self,
        left: Footstep,
        right: Footstep,
        push: Option<Push>,
    ) -> Result<DoubleStepReport, RobotError> {
        let engine = &mut self.walker.engine;
        engine
            .push_footstep(Foot::Left, left)
            .map_err(WalkError::from)?;
        engine
            .push_footstep(Foot::Right, right)
            .map_err(WalkError::from)?;
        let half = self.params.half_period();
        let first = self.step_end == 0.0;
        self.step_end += if first { 3.0 * half } else { 2.0 * half };
        let dt = self.world.config().dt;
        let mut report = DoubleStepReport::default();
        let first_tick = self.ticks;
        let ticks = ((self.step_end + 1e-9) / dt).floor() as u64 - first_tick;
        let window = push.map(|p| {
            let start = first_tick + (p.phase * ticks as f64).floor() as u64;
            let length = ((p.duration / dt).round() as u64).max(1);
            (start..start + length, p.impulse / length as f64)
        });
        while (self.ticks + 1) as f64 * dt <= self.step_end + 1e-9 {
            if let Some((range, impulse)) = &window
                && range.contains(&self.ticks)
            {
                self.world.push(*impulse)?;
                report.pushed_ticks += 1;
            }
            let tick = self.walker.tick(dt)?;
            let t = self.apply(&tick)?;
            report.ticks += 1;
            report.touched_ticks += u32::from(self.world.robot_touches_obstacle());
            report.max_tilt[0] = report.max_tilt[0].max(t.fused.roll.abs());
            report.max_tilt[1] = report.max_tilt[1].max(t.fused.pitch.abs());
            if t.fell || t.blew_up {
                (report.fell, report.blew_up) = (t.fell, t.blew_up);
                break;
            }
        }
        Ok(report)
    }

    /// One control tick of a walker's output: its joint targets sent, one physics step taken
    /// and the torso checked. [`Self::double_step`] runs this with the robot's own walker;
    /// other drivers (`walking::simulate`) bring theirs.
    pub fn apply(&mut self, tick: &WalkTick) -> Result<TickReport, RobotError> {
        let mut targets = *self.world.targets();
        for (&slot, (_, q)) in self.joint_map.iter().zip(tick.joint_targets()) {
            targets[slot] = q;
        }
        self.world.set_targets(&targets)?;
        let outcome = self.world.step();
        self.ticks += 1;
        self.take_frame();
        let fused = self.world.sensors().fused;
        let tilted = fused.roll.abs() > FALL_THRESHOLD
            || fused.pitch.abs() > FALL_THRESHOLD
            || !fused.upright;
        let blew_up = matches!(outcome, StepOutcome::BlownUp(_));
        let fell = tilted && !blew_up;
        self.fallen |= fell || blew_up;
        Ok(TickReport {
            fused,
            fell,
            blew_up,
        })
    }

    /// The navigation pose: the base link (torso frame) projected onto the ground (§5.1.2).
    pub fn pose(&self) -> Pose2 {
        pose_of(&self.world.sensors())
    }

    /// Where the simulated feet are: the `l_sole` / `r_sole` frames projected onto the ground.
    pub fn feet(&self) -> Feet {
        feet_of(&self.world.sensors())
    }
}

/// The navigation pose in one sensor reading: the torso frame projected onto the ground.
pub fn pose_of(s: &Sensors) -> Pose2 {
    project(&s.base_pose.translation.vector, &s.base_pose.rotation)
}

/// The ground-projected sole frames in one sensor reading.
pub fn feet_of(s: &Sensors) -> Feet {
    let [l, r] = s
        .sole_poses
        .map(|p| project(&p.translation.vector, &p.rotation));
    Feet { left: l, right: r }
}
