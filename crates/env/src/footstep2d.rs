//! `Footstep2d`: the thesis' fast geometric footstep environment (§5.1.1).
//!
//! The feet move exactly as the footstep geometry of `walk` places them; the navigation pose
//! is their mean. Everything else — scenarios, observation, reward, termination — is the shared
//! [`FootstepTask`].

use crate::api::BoxSpace;
use crate::api::{
    Env, EnvError, EnvSpec, Transition, check_action, check_observation, state_from_json,
    state_to_json,
};
use crate::evaluation::ScenarioEnv;
use crate::footstep::Scenario;
use crate::footstep::task::{ACTION_DIM, FootstepTask, RewardTerms, StepEvents, TaskConfig};
use crate::footstep3d::STANDING_FOOTPRINT;
use serde::{Deserialize, Serialize};
use walk::{Feet, FootstepGeometry, Pose2};

/// The options of the 2D model beyond the task's (`[env.footstep2d]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Footstep2dOptions {
    /// Keep the flying foot at least 0.12 m from the support foot laterally (spec §1);
    /// off by default, as in the thesis.
    #[serde(default)]
    pub foot_collision: bool,
    /// A training aid: a double step that pushes the simulated robot's standing body
    /// ([`STANDING_FOOTPRINT`]) into a robot obstacle — overlapping it, deeper than before the
    /// step — is a collision, so that the 2D model teaches the turns and approaches a body of
    /// that shape needs next to obstacles (stepping out of an overlap the start already has
    /// is allowed). Off (the thesis' torso circle only) by default and in every evaluation.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub body_collision: bool,
}

/// Options of [`Footstep2d`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Footstep2dConfig {
    /// The task's options (obstacles, noise, episode length).
    pub task: TaskConfig,
    /// The model's own options.
    pub options: Footstep2dOptions,
}

impl Footstep2dConfig {
    /// The training configuration with the given options and no foot-collision clamp.
    pub fn new(obstacles: bool, noise: bool) -> Self {
        Footstep2dConfig {
            task: TaskConfig::new(obstacles, noise),
            options: Footstep2dOptions::default(),
        }
    }
}

/// The 2D footstep environment.
pub struct Footstep2d {
    spec: EnvSpec,
    task: FootstepTask,
    geometry: FootstepGeometry,
    feet: Feet,
    body_collision: bool,
    over: bool,
}

impl Footstep2d {
    /// An environment with the given options; call [`Env::reset`] or [`ScenarioEnv::reset_to`].
    pub fn new(config: Footstep2dConfig) -> Self {
        let geometry = FootstepGeometry {
            min_foot_separation: config
                .options
                .foot_collision
                .then_some(FootstepGeometry::MIN_FOOT_SEPARATION),
            ..FootstepGeometry::default()
        };
        Footstep2d {
            spec: EnvSpec {
                name: "footstep2d".into(),
                observation: config.task.observation_space(),
                action: BoxSpace::uniform(ACTION_DIM, -1.0, 1.0),
                max_episode_steps: config.task.max_steps,
            },
            task: FootstepTask::new(config.task),
            geometry,
            feet: Feet::standing(geometry.foot_distance),
            body_collision: config.options.body_collision,
            over: true,
        }
    }

    fn begin(&mut self, scenario: Scenario, obs: &mut [f32]) {
        self.feet = Feet::standing(self.geometry.foot_distance);
        self.task.begin(scenario, &self.feet.navigation_pose(), obs);
        self.over = false;
    }

    /// The feet, where the last step put them.
    pub fn feet(&self) -> &Feet {
        &self.feet
    }

    /// The robot's true navigation pose: the mean of the feet.
    pub fn pose(&self) -> Pose2 {
        self.feet.navigation_pose()
    }

    /// The terms of the last step's reward.
    pub fn last_reward_terms(&self) -> &RewardTerms {
        self.task.last_reward_terms()
    }

    /// With `body_collision`, whether the step from `before` to the current pose pushed the
    /// standing body into a robot obstacle: it overlaps one now, deeper than it did before.
    fn pushed_into_an_obstacle(&self, before: &Pose2) -> bool {
        if !self.body_collision {
            return false;
        }
        let scenario = self.task.scenario();
        let clearance = |pose: &Pose2| scenario.body_clearance(pose, &STANDING_FOOTPRINT);
        match (clearance(&self.pose()), clearance(before)) {
            (Some(now), Some(then)) => now < 0.0 && now < then,
            _ => false,
        }
    }
}

impl ScenarioEnv for Footstep2d {
    fn reset_to(&mut self, scenario: Scenario, seed: u64, obs: &mut [f32]) -> Result<(), EnvError> {
        check_observation(&self.spec, obs)?;
        self.task.reseed(seed);
        self.begin(scenario, obs);
        Ok(())
    }

    fn task(&self) -> &FootstepTask {
        &self.task
    }

    fn pose(&self) -> Pose2 {
        Footstep2d::pose(self)
    }

    fn feet(&self) -> Feet {
        self.feet
    }

    fn last_reward_terms(&self) -> RewardTerms {
        *self.task.last_reward_terms()
    }

    /// Never: in the 2D model touching an obstacle is a collision, which ends the episode.
    fn touched_obstacle(&self) -> bool {
        false
    }
}

impl Env for Footstep2d {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_observation(&self.spec, obs)?;
        if let Some(seed) = seed {
            self.task.reseed(seed);
        }
        let scenario = self.task.sample_scenario();
        self.begin(scenario, obs);
        Ok(())
    }

    /// Takes a double step. Components outside [−1, 1] are clipped (the continuity reward and
    /// the observed history see the clipped values); NaN or infinite components are an error.
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<Transition, EnvError> {
        check_action(&self.spec, action)?;
        check_observation(&self.spec, obs)?;
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        let proposed: [f64; ACTION_DIM] =
            std::array::from_fn(|i| f64::from(action[i]).clamp(-1.0, 1.0));
        let a = self
            .task
            .shield(&self.pose(), &self.feet, &self.geometry, &proposed);
        let before = self.pose();
        self.feet = self.geometry.double_step(&self.feet, &a);
        let events = StepEvents {
            collision: self.pushed_into_an_obstacle(&before),
            ..StepEvents::default()
        };
        let t = self
            .task
            .step(&self.feet.navigation_pose(), &a, events, obs);
        self.over = t.done();
        Ok(t)
    }

    fn save_state(&self) -> Option<serde_json::Value> {
        state_to_json(&(&self.feet, &self.task, self.over))
    }

    fn load_state(&mut self, state: serde_json::Value) -> Result<(), EnvError> {
        let (feet, task, over): (Feet, FootstepTask, bool) = state_from_json(&self.spec, state)?;
        if task.config() != self.task.config() {
            return Err(EnvError::State {
                env: self.spec.name.clone(),
                message: format!(
                    "saved with {:?}, this environment has {:?}",
                    task.config(),
                    self.task.config()
                ),
            });
        }
        (self.feet, self.task, self.over) = (feet, task, over);
        Ok(())
    }
}
