//! `Footstep3d`: the thesis' 3D footstep environment (§5.1.2) on the walking engine and the
//! rapier Wolfgang-OP.
//!
//! An action is the same double step as in [`crate::Footstep2d`] (spec §1): the two single
//! steps go to the walking engine in footstep mode, whose joint targets drive the simulated
//! robot until the double step ends ([`robot`]). The navigation pose is the base link (torso
//! frame) projected onto the ground; a fused roll or pitch beyond [`robot::FALL_THRESHOLD`] is
//! a fall and ends the episode. Obstacles and the ball are physical: the robot bumps into them,
//! which does not end the episode (thesis §5.1.2) unless `terminate_on_ball_contact` asks for
//! it (§6.2.2). Observation, reward, goals and noise are the shared [`FootstepTask`], so policies
//! move between the 2D and the 3D environment (§6.3).
//!
//! [`Env::save_state`] writes the task, the randomisation generator and the whole simulated
//! robot (physics snapshot, walking engine mid-step, step clock), so a checkpointed training
//! run resumes bit for bit; a state is about 0.2 MB of JSON.

pub mod gap;
pub mod imu;
pub mod options;
pub mod randomisation;
pub mod robot;
pub mod walking;

use crate::api::{
    BoxSpace, Env, EnvError, EnvSpec, Transition, check_action, check_observation, differences,
    state_from_json, state_to_json,
};
use crate::evaluation::ScenarioEnv;
use crate::footstep::task::{ACTION_DIM, FootstepTask, RewardTerms, StepEvents, TaskConfig};
use crate::footstep::{Footprint, Scenario};
use crate::seeding::EnvRng;
use nalgebra::Vector2;
pub use options::{Footstep3dOptions, PhysicsOptions};
use physics::{Obstacle, Scene, WorldConfig};
use rand::SeedableRng;
pub use randomisation::{DomainRandomisation, Pushes};
use robot::{RobotError, RobotFrame, SimRobot, SimRobotState};
use serde::{Deserialize, Serialize};
use walk::{Feet, FootstepGeometry, Pose2, WalkParams};

/// Height of the simulated robot obstacles: taller than the robot (about 0.8 m) [m].
pub const OBSTACLE_HEIGHT: f64 = 1.0;
/// The ball counts as touched once it has moved this far from where it lay [m]; only the
/// robot moves it.
pub const BALL_CONTACT_DISPLACEMENT: f64 = 0.01;

/// The ground rectangle the simulated Wolfgang-OP's collision boxes cover at its standing
/// pose, round its navigation pose (checked against the simulation by the test
/// `the_standing_robot_is_wider_than_the_thesis_robot_radius`): wider than the scenarios'
/// robot radius of 0.1 m, which is all the scenario generator keeps free.
pub const STANDING_FOOTPRINT: Footprint = Footprint {
    back: 0.161,
    front: 0.129,
    right: 0.146,
    left: 0.145,
};

/// Options of [`Footstep3d`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Footstep3dConfig {
    /// The task's options (obstacles, noise, episode length). Its geometric collision rule
    /// is off (in 3D obstacles are bodies the robot bumps into, spec §2), except in training
    /// with `env.collision_margin`.
    pub task: TaskConfig,
    /// The simulated robot's own options: ball contact, physics, randomisation.
    pub options: Footstep3dOptions,
}

impl Footstep3dConfig {
    /// The training configuration with the given options: no collision termination, default
    /// physics, no randomisation.
    pub fn new(obstacles: bool, noise: bool) -> Self {
        let mut task = TaskConfig::new(obstacles, noise);
        task.collision_terminates = false;
        Footstep3dConfig {
            task,
            options: Footstep3dOptions::default(),
        }
    }
}

/// The 3D footstep environment.
pub struct Footstep3d {
    spec: EnvSpec,
    config: Footstep3dConfig,
    task: FootstepTask,
    geometry: FootstepGeometry,
    robot: SimRobot,
    /// The simulation settings of the current episode (randomised ones included).
    world_config: WorldConfig,
    rng: EnvRng,
    ball_start: Option<Vector2<f64>>,
    over: bool,
    /// A robot part touched an obstacle during the last step.
    touched_obstacle: bool,
    /// Record a frame every this many physics steps ([`Footstep3d::record_frames`]).
    record_every: Option<u64>,
}

/// The physics scene of a scenario: robot obstacles as fixed cylinders, the ball as a ball.
pub fn scene_of(scenario: &Scenario) -> Scene {
    Scene {
        obstacles: scenario
            .obstacles
            .iter()
            .map(|c| Obstacle {
                center: Vector2::new(c.x, c.y),
                radius: c.radius,
                height: OBSTACLE_HEIGHT,
            })
            .collect(),
        ball: scenario.ball.map(|b| Vector2::new(b.x, b.y)),
    }
}

/// What [`Footstep3d`] saves: everything its future depends on.
#[derive(Serialize, Deserialize)]
struct SavedState {
    config: Footstep3dConfig,
    task: FootstepTask,
    robot: SimRobotState,
    rng: EnvRng,
    ball_start: Option<Vector2<f64>>,
    over: bool,
    /// Absent from states saved before contacts were recorded.
    #[serde(default)]
    touched_obstacle: bool,
}

/// A physics error as an environment error.
fn simulation(e: impl std::fmt::Display) -> EnvError {
    EnvError::Simulation(e.to_string())
}

impl Footstep3d {
    /// An environment with the given options; call [`Env::reset`] or [`ScenarioEnv::reset_to`].
    /// Fails with the offending field named if an option is out of range.
    pub fn new(config: Footstep3dConfig) -> Result<Self, EnvError> {
        config.options.validate()?;
        let params = WalkParams::default();
        let world_config = config.options.physics.world_config();
        let robot = SimRobot::new(world_config.clone(), params).map_err(simulation)?;
        let mut observation = config.task.observation_space();
        let (low, high) = config.options.imu.bounds();
        observation.low.extend(low);
        observation.high.extend(high);
        Ok(Footstep3d {
            spec: EnvSpec {
                name: "footstep3d".into(),
                observation,
                action: BoxSpace::uniform(ACTION_DIM, -1.0, 1.0),
                max_episode_steps: config.task.max_steps,
            },
            config,
            task: FootstepTask::new(config.task),
            // The 2D model's footstep scaling; the engine adds its foot-separation clamp.
            geometry: FootstepGeometry::default(),
            robot,
            world_config,
            rng: EnvRng::seed_from_u64(0),
            ball_start: None,
            touched_obstacle: false,
            over: true,
            record_every: None,
        })
    }

    /// Records the robot's link boxes every `every` physics steps of each episode, from its
    /// reset on (see [`SimRobot::record`]); `None` stops. The simulation is unchanged.
    pub fn record_frames(&mut self, every: Option<u64>) {
        self.record_every = every;
        self.robot.record(every);
    }

    /// The frames of the current episode recorded so far.
    pub fn frames(&self) -> &[RobotFrame] {
        self.robot.frames()
    }

    fn begin(&mut self, scenario: Scenario, obs: &mut [f32]) -> Result<(), EnvError> {
        let base = self.config.options.physics.world_config();
        let world_config = self
            .config
            .options
            .randomisation
            .sample(&base, &mut self.rng);
        if world_config != self.world_config {
            self.robot =
                SimRobot::new(world_config.clone(), *self.robot.params()).map_err(simulation)?;
            self.robot.record(self.record_every);
            self.world_config = world_config;
        }
        let scene = scene_of(&scenario);
        self.robot
            .reset(&Scenario::START, &scene)
            .map_err(simulation)?;
        self.ball_start = scene.ball;
        let (task_obs, imu_obs) = obs.split_at_mut(self.config.task.observation_dim());
        self.task.begin(scenario, &self.robot.pose(), task_obs);
        let fused = self.robot.world().sensors().fused;
        self.observe_imu([fused.roll, fused.pitch], imu_obs);
        // No physics step has run since the reset, so no contact is known yet; the reset
        // stands the robot on both feet.
        if let Some(contacts) = imu_obs.get_mut(imu::CONTACTS) {
            contacts.fill(1.0);
        }
        self.over = false;
        self.touched_obstacle = false;
        Ok(())
    }

    /// Writes the IMU part of the observation, if the options ask for one.
    fn observe_imu(&mut self, max_tilt: [f64; 2], out: &mut [f32]) {
        let imu = self.config.options.imu;
        if imu.observe {
            imu.write(&self.robot.world().sensors(), max_tilt, &mut self.rng, out);
        }
    }

    /// Where the simulated feet are: the sole frames projected onto the ground.
    pub fn feet(&self) -> Feet {
        self.robot.feet()
    }

    /// The robot's true navigation pose: the base link projected onto the ground.
    pub fn pose(&self) -> Pose2 {
        self.robot.pose()
    }

    /// The terms of the last step's reward.
    pub fn last_reward_terms(&self) -> &RewardTerms {
        self.task.last_reward_terms()
    }

    /// The simulated robot (physics world and walking engine), for measurements.
    pub fn robot(&self) -> &SimRobot {
        &self.robot
    }

    /// Whether the ball has been moved off its resting place (by the robot).
    fn ball_touched(&self) -> bool {
        match (self.ball_start, self.robot.world().ball_position()) {
            (Some(start), Some(now)) => (now.xy() - start).norm() > BALL_CONTACT_DISPLACEMENT,
            _ => false,
        }
    }
}

impl ScenarioEnv for Footstep3d {
    fn reset_to(&mut self, scenario: Scenario, seed: u64, obs: &mut [f32]) -> Result<(), EnvError> {
        check_observation(&self.spec, obs)?;
        self.task.reseed(seed);
        self.rng = randomisation::rng_for_seed(seed);
        self.begin(scenario, obs)
    }

    fn task(&self) -> &FootstepTask {
        &self.task
    }

    fn pose(&self) -> Pose2 {
        self.robot.pose()
    }

    fn feet(&self) -> Feet {
        self.robot.feet()
    }

    fn last_reward_terms(&self) -> RewardTerms {
        *self.task.last_reward_terms()
    }

    fn touched_obstacle(&self) -> bool {
        self.touched_obstacle
    }
}

impl Env for Footstep3d {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_observation(&self.spec, obs)?;
        if let Some(seed) = seed {
            self.task.reseed(seed);
            self.rng = randomisation::rng_for_seed(seed);
        }
        let scenario = self.task.sample_scenario();
        self.begin(scenario, obs)
    }

    /// Walks a double step. Components outside [−1, 1] are clipped (the continuity reward and
    /// the observed history see the clipped values); NaN or infinite components are an error.
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<Transition, EnvError> {
        check_action(&self.spec, action)?;
        check_observation(&self.spec, obs)?;
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        let proposed: [f64; ACTION_DIM] =
            std::array::from_fn(|i| f64::from(action[i]).clamp(-1.0, 1.0));
        let a = self.task.shield(
            &self.robot.pose(),
            &self.robot.feet(),
            &self.geometry,
            &proposed,
        );
        let left = self.geometry.scale([a[0], a[1], a[2]]);
        let right = self.geometry.scale([a[3], a[4], a[5]]);
        let push = self.config.options.randomisation.push(&mut self.rng);
        let report = self
            .robot
            .double_step(left, right, push)
            .map_err(simulation)?;
        let events = StepEvents {
            fell: report.fell,
            blew_up: report.blew_up,
            collision: self.config.options.terminate_on_ball_contact && self.ball_touched(),
            penalty: self.config.options.contact_penalty * f64::from(report.touched_ticks)
                / f64::from(report.ticks.max(1))
                + if report.fell {
                    self.config.options.fall_penalty
                } else {
                    0.0
                },
        };
        let (task_obs, imu_obs) = obs.split_at_mut(self.config.task.observation_dim());
        let t = self.task.step(&self.robot.pose(), &a, events, task_obs);
        self.observe_imu(report.max_tilt, imu_obs);
        self.over = t.done();
        self.touched_obstacle = report.touched_ticks > 0;
        Ok(t)
    }

    /// The task, the randomisation generator and the simulated robot; `None` only if the
    /// physics state could not be encoded.
    fn save_state(&self) -> Option<serde_json::Value> {
        let saved = SavedState {
            config: self.config,
            task: self.task.clone(),
            robot: self.robot.save().ok()?,
            rng: self.rng.clone(),
            ball_start: self.ball_start,
            over: self.over,
            touched_obstacle: self.touched_obstacle,
        };
        state_to_json(&saved)
    }

    /// Restores a state of a `Footstep3d` with the same options (the error names each option
    /// that differs). The episode's simulation settings (randomised ones included) come with
    /// the state; the robot model is rebuilt only if they differ from the current episode's.
    /// On error the environment is unchanged.
    fn load_state(&mut self, state: serde_json::Value) -> Result<(), EnvError> {
        let saved: SavedState = state_from_json(&self.spec, state)?;
        let mismatch = |message: String| EnvError::State {
            env: self.spec.name.clone(),
            message,
        };
        let options = differences(&saved.config, &self.config);
        if !options.is_empty() {
            return Err(mismatch(format!(
                "it was saved with other options: {}",
                options.join("; ")
            )));
        }
        if saved.task.config() != &self.config.task {
            return Err(mismatch(format!(
                "its task has options {:?}, not {:?} as its environment",
                saved.task.config(),
                self.config.task
            )));
        }
        let robot_error = |e: RobotError| mismatch(e.to_string());
        let world_config = saved.robot.world_config().clone();
        if world_config == self.world_config {
            self.robot.restore(&saved.robot).map_err(robot_error)?;
        } else {
            let mut robot =
                SimRobot::new(world_config.clone(), *self.robot.params()).map_err(robot_error)?;
            robot.restore(&saved.robot).map_err(robot_error)?;
            self.robot = robot;
            self.world_config = world_config;
        }
        self.task = saved.task;
        self.rng = saved.rng;
        self.ball_start = saved.ball_start;
        self.over = saved.over;
        self.touched_obstacle = saved.touched_obstacle;
        Ok(())
    }
}
