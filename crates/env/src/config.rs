//! The environment as a value: which environment, with every option it has.
//!
//! An [`EnvConfig`] is what a user writes as the `[env]` table of a training TOML, what a run
//! directory's `config.toml` and a policy's `policy.json` record, and what resume, eval,
//! render and report read back. It builds one environment ([`EnvConfig::build`],
//! [`EnvConfig::build_footstep`]) or many, and knows the observation's labels. Unknown keys and
//! out-of-range values are errors that name the key.
//!
//! ```toml
//! [env]
//! name = "footstep3d"        # footstep2d (default), footstep3d or pendulum
//! obstacles = true           # footstep task: obstacles and 36 rays (spec §2, §3)
//! noise = false              # footstep task: localization noise (spec §7)
//! max_steps = 100            # episode truncation
//! collision_margin = 0.0     # training only: a wider collision radius (0.1 m + this)
//! [env.shield]               # footstep task: a safety layer that shortens unsafe steps
//! margin = 0.0
//! [env.layout]               # footstep task: obstacles of sampled training scenarios
//! per_site = 3
//! offset_sigma = 0.5
//! [env.footstep2d]
//! foot_collision = false     # keep the feet 0.12 m apart laterally (spec §1)
//! body_collision = false     # training only: pushing the 3D robot's body into an obstacle collides
//! [env.route]                # footstep task: points ahead on a global plan (footstep::route)
//! waypoints = 4
//! spacing = 0.25
//! replan_distance = 0.2
//! # no_path_radius = 0.1     # unset: where the costmap has no path, plan for this robot radius
//! [env.footstep3d]
//! terminate_on_ball_contact = false
//! contact_penalty = 0.0      # training only: reward lost per double step spent pushing on obstacles
//! fall_penalty = 0.0         # training only: reward lost in the double step that falls
//! [env.footstep3d.physics]
//! dt = 0.012
//! ground_friction = 0.5
//! [env.footstep3d.imu]
//! observe = false            # fused roll/pitch, gyro and foot contacts appended (thesis §9)
//! [env.footstep3d.randomisation]
//! friction = [0.35, 0.65]
//! pushes = { probability = 0.1, impulse_ns = [1.0, 3.0] }
//! ```

use crate::api::{Env, EnvError, EnvSpec, Transition};
use crate::evaluation::ScenarioEnv;
use crate::footstep::task::{RewardTerms, TRAINING_MAX_STEPS, TaskConfig};
use crate::footstep::{FootstepTask, ObstacleLayout, RouteOptions, Scenario, ShieldOptions};
use crate::footstep2d::{Footstep2d, Footstep2dConfig, Footstep2dOptions};
use crate::footstep3d::{Footstep3d, Footstep3dConfig, Footstep3dOptions};
use crate::pendulum::{PENDULUM_OBSERVATION_LABELS, Pendulum};
use serde::{Deserialize, Serialize};
use walk::{Feet, Pose2, WalkParams};

/// The environments there are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum EnvName {
    /// The fast geometric footstep model (thesis §5.1.1).
    #[default]
    Footstep2d,
    /// The walking engine driving the simulated Wolfgang-OP (thesis §5.1.2); same spaces as
    /// footstep2d.
    Footstep3d,
    /// Gymnasium's Pendulum-v1, to check a learner on a task with known results.
    Pendulum,
}

impl EnvName {
    /// The name as configurations and the command line spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            EnvName::Footstep2d => "footstep2d",
            EnvName::Footstep3d => "footstep3d",
            EnvName::Pendulum => "pendulum",
        }
    }

    /// Whether this is an environment of the footstep task (scenarios, obstacles, noise).
    pub fn is_footstep(self) -> bool {
        self != EnvName::Pendulum
    }
}

impl std::fmt::Display for EnvName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

fn training_max_steps() -> u32 {
    TRAINING_MAX_STEPS
}

/// Which environment, with all its options (the `[env]` table).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvConfig {
    /// The environment.
    #[serde(default)]
    pub name: EnvName,
    /// Footstep task: obstacles in the scenarios, 36 rays in the observation (spec §2, §3).
    #[serde(default)]
    pub obstacles: bool,
    /// Footstep task: localization noise on the observed pose (spec §7).
    #[serde(default)]
    pub noise: bool,
    /// Steps after which an episode is truncated (footstep task; default 100, the training
    /// limit; evaluation uses 196, i.e. 100 s of walking).
    #[serde(default = "training_max_steps")]
    pub max_steps: u32,
    /// Footstep task: the points ahead on a global plan around the obstacles, appended to the
    /// observation (none by default: the thesis' observation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub route: Option<RouteOptions>,
    /// Footstep task: how sampled training scenarios place their obstacles (thesis §5.1's
    /// by default; scenario sets are unaffected).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layout: Option<ObstacleLayout>,
    /// Footstep task, training only: a torso closer than 0.1 m plus this margin [m] to an
    /// obstacle is a collision that ends the episode ([`TaskConfig::collision_margin`]); in
    /// footstep3d, whose obstacles are bodies, a margin turns this geometric rule on. 0, the
    /// thesis' rules, by default; evaluations always judge by them ([`EnvConfig::judged`]).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub collision_margin: f64,
    /// Footstep task: the safety layer between the policy and the robot (none by default;
    /// [`crate::footstep::shield`]). It is part of the controller: evaluations keep it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield: Option<ShieldOptions>,
    /// Options of footstep2d (only with `name = "footstep2d"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub footstep2d: Option<Footstep2dOptions>,
    /// Options of footstep3d (only with `name = "footstep3d"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub footstep3d: Option<Footstep3dOptions>,
}

impl Default for EnvConfig {
    /// footstep2d with every option at its default, its options table not filled in yet (see
    /// [`EnvConfig::resolved`]).
    fn default() -> Self {
        EnvConfig {
            name: EnvName::Footstep2d,
            obstacles: false,
            noise: false,
            max_steps: TRAINING_MAX_STEPS,
            route: None,
            layout: None,
            collision_margin: 0.0,
            shield: None,
            footstep2d: None,
            footstep3d: None,
        }
    }
}

/// The longest episode a configuration may ask for.
pub const MAX_EPISODE_STEPS: u32 = 100_000;

/// The widest training collision margin a configuration may ask for [m]: the robot's own
/// radius again.
pub const MAX_COLLISION_MARGIN: f64 = 0.1;

/// For `skip_serializing_if`: an option at zero (its default, off) is left out of recorded
/// configurations, so that they read as before the option existed.
pub(crate) fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl EnvConfig {
    /// `name` with the given task options and every other option at its default.
    pub fn new(name: EnvName, obstacles: bool, noise: bool) -> Self {
        EnvConfig {
            name,
            obstacles,
            noise,
            ..EnvConfig::default()
        }
        .resolved()
    }

    /// The same configuration with the options table of its environment filled in (defaults
    /// where not given), so that a recorded configuration shows every option.
    pub fn resolved(mut self) -> Self {
        match self.name {
            EnvName::Footstep2d => {
                self.footstep2d.get_or_insert_with(Default::default);
            }
            EnvName::Footstep3d => {
                self.footstep3d.get_or_insert_with(Default::default);
            }
            EnvName::Pendulum => {}
        }
        self
    }

    /// Checks that the options fit the environment and lie in their ranges; the error names
    /// the key, its value and what is allowed.
    pub fn validate(&self) -> Result<(), EnvError> {
        let misplaced = |table: &str| {
            Err(EnvError::Config(format!(
                "env.{table}: options of {table}, but env.name = {:?}",
                self.name.as_str()
            )))
        };
        if self.footstep2d.is_some() && self.name != EnvName::Footstep2d {
            return misplaced("footstep2d");
        }
        if self.footstep3d.is_some() && self.name != EnvName::Footstep3d {
            return misplaced("footstep3d");
        }
        if self.name == EnvName::Pendulum && (self.obstacles || self.noise) {
            return Err(EnvError::Config(
                "env.obstacles and env.noise are options of the footstep environments, not of pendulum".into(),
            ));
        }
        let footstep_only = |key: &str| {
            if self.name == EnvName::Pendulum {
                return Err(EnvError::Config(format!(
                    "env.{key}: an option of the footstep environments, not of pendulum"
                )));
            }
            Ok(())
        };
        if let Some(route) = &self.route {
            footstep_only("route")?;
            route.validate()?;
        }
        if let Some(layout) = &self.layout {
            footstep_only("layout")?;
            layout.validate().map_err(EnvError::Config)?;
        }
        if let Some(shield) = &self.shield {
            footstep_only("shield")?;
            shield.validate()?;
        }
        if self.collision_margin != 0.0 {
            if self.name == EnvName::Pendulum {
                return Err(EnvError::Config(format!(
                    "env.collision_margin = {}: an option of the footstep environments, not of pendulum",
                    self.collision_margin
                )));
            }
            if !(0.0..=MAX_COLLISION_MARGIN).contains(&self.collision_margin) {
                return Err(EnvError::Config(format!(
                    "env.collision_margin = {}: must be in [0, {MAX_COLLISION_MARGIN}] m",
                    self.collision_margin
                )));
            }
        }
        if !(1..=MAX_EPISODE_STEPS).contains(&self.max_steps) {
            return Err(EnvError::Config(format!(
                "env.max_steps = {}: must be in 1..={MAX_EPISODE_STEPS}",
                self.max_steps
            )));
        }
        if let Some(options) = &self.footstep3d {
            options.validate()?;
        }
        Ok(())
    }

    /// The footstep task's options of this configuration.
    pub fn task(&self) -> TaskConfig {
        let mut task = TaskConfig::new(self.obstacles, self.noise);
        task.max_steps = self.max_steps;
        task.route = self.route;
        task.layout = self.layout;
        task.collision_margin = self.collision_margin;
        task.shield = self.shield;
        task
    }

    /// The same environment as evaluations judge it: by the thesis' collision rule and reward,
    /// without the training margin, the body collisions and the contact and fall penalties.
    /// Periodic evaluations during training use it, so that `best/` is chosen by the rules the
    /// evaluation suite applies.
    pub fn judged(mut self) -> Self {
        self.collision_margin = 0.0;
        if let Some(options) = &mut self.footstep2d {
            options.body_collision = false;
        }
        if let Some(options) = &mut self.footstep3d {
            options.contact_penalty = 0.0;
            options.fall_penalty = 0.0;
        }
        self
    }

    /// The same environment with another episode limit (evaluation runs 196 steps).
    pub fn with_max_steps(mut self, max_steps: u32) -> Self {
        self.max_steps = max_steps;
        self
    }

    /// The 2D environment's configuration.
    pub fn footstep2d_config(&self) -> Footstep2dConfig {
        Footstep2dConfig {
            task: self.task(),
            options: self.footstep2d.unwrap_or_default(),
        }
    }

    /// The 3D environment's configuration (obstacles are bodies there: collisions do not end
    /// an episode, spec §2, unless a training margin asks for the geometric rule).
    pub fn footstep3d_config(&self) -> Footstep3dConfig {
        let mut task = self.task();
        task.collision_terminates = self.collision_margin > 0.0;
        Footstep3dConfig {
            task,
            options: self.footstep3d.unwrap_or_default(),
        }
    }

    /// Builds one environment.
    pub fn build(&self) -> Result<AnyEnv, EnvError> {
        self.validate()?;
        Ok(match self.name {
            EnvName::Pendulum => AnyEnv::Pendulum(Pendulum::new()),
            _ => AnyEnv::Footstep(self.build_footstep()?),
        })
    }

    /// Builds `n` environments (one per `VecEnv` slot or per scenario).
    pub fn build_many(&self, n: usize) -> Result<Vec<AnyEnv>, EnvError> {
        (0..n).map(|_| self.build()).collect()
    }

    /// Builds one environment of the footstep task; an error for pendulum.
    pub fn build_footstep(&self) -> Result<FootstepEnv, EnvError> {
        self.validate()?;
        match self.name {
            EnvName::Footstep2d => Ok(FootstepEnv::D2(Footstep2d::new(self.footstep2d_config()))),
            EnvName::Footstep3d => Ok(FootstepEnv::D3(Box::new(Footstep3d::new(
                self.footstep3d_config(),
            )?))),
            EnvName::Pendulum => Err(EnvError::Config(
                "env.name = \"pendulum\": this needs an environment of the footstep task (footstep2d or footstep3d)".into(),
            )),
        }
    }

    /// The walking parameters the environment's feet follow: its footstep limits (the scale
    /// of an action, spec §1) and the walking engine's velocity rule, for controllers that
    /// command footsteps or velocities (the baseline). Both models use the 2022 Wolfgang
    /// parameters.
    pub fn walk_params(&self) -> WalkParams {
        WalkParams::default()
    }

    /// Whether the observation ends with the simulated robot's IMU values (footstep3d's
    /// `[env.footstep3d.imu] observe`).
    pub fn observes_imu(&self) -> bool {
        self.name == EnvName::Footstep3d && self.footstep3d.is_some_and(|o| o.imu.observe)
    }

    /// What each observation value is, in order.
    pub fn observation_labels(&self) -> Vec<String> {
        match self.name {
            EnvName::Pendulum => PENDULUM_OBSERVATION_LABELS.map(String::from).to_vec(),
            _ => {
                let mut labels = self.task().observation_labels();
                if let Some(options) = self.footstep3d.filter(|_| self.name == EnvName::Footstep3d)
                {
                    labels.extend(options.imu.labels());
                }
                labels
            }
        }
    }

    /// A short name for run directories: `footstep2d`, `footstep2d-obstacles-noise`, ….
    pub fn slug(&self) -> String {
        let mut name = self.name.as_str().to_string();
        if self.obstacles {
            name += "-obstacles";
        }
        if self.noise {
            name += "-noise";
        }
        name
    }

    /// The environment and its task options in words: `footstep2d with obstacles and noise`
    /// (and the route, if observed).
    pub fn describe(&self) -> String {
        let options = match (self.obstacles, self.noise) {
            (true, true) => " with obstacles and noise",
            (true, false) => " with obstacles",
            (false, true) => " with noise",
            (false, false) => "",
        };
        let route = self
            .route
            .map_or(String::new(), |r| format!(", {}", r.describe()));
        let shield = self
            .shield
            .map_or(String::new(), |s| format!(", {}", s.describe()));
        let margin = if self.collision_margin > 0.0 {
            format!(
                ", trained with a {} m collision margin",
                self.collision_margin
            )
        } else {
            String::new()
        };
        let penalty = match self.footstep3d.map_or(0.0, |o| o.contact_penalty) {
            0.0 => String::new(),
            p => format!(", trained with a contact penalty of {p}"),
        };
        let fall = match self.footstep3d.map_or(0.0, |o| o.fall_penalty) {
            0.0 => String::new(),
            p => format!(", trained with a fall penalty of {p}"),
        };
        let body = if self.footstep2d.is_some_and(|o| o.body_collision) {
            ", trained with the 3D robot's body colliding"
        } else {
            ""
        };
        format!(
            "{}{options}{route}{shield}{margin}{body}{penalty}{fall}",
            self.name
        )
    }
}

/// An environment of the footstep task, 2D or 3D: what evaluation, rendering and replay use.
// Environments are built once and live in a `Vec` for a whole run: their size does not matter.
#[allow(clippy::large_enum_variant)]
pub enum FootstepEnv {
    /// The geometric model.
    D2(Footstep2d),
    /// The simulated robot.
    D3(Box<Footstep3d>),
}

/// Any environment an [`EnvConfig`] builds: what training uses.
#[allow(clippy::large_enum_variant)]
pub enum AnyEnv {
    /// footstep2d or footstep3d.
    Footstep(FootstepEnv),
    /// Pendulum-v1.
    Pendulum(Pendulum),
}

impl FootstepEnv {
    fn inner(&self) -> &dyn ScenarioEnv {
        match self {
            FootstepEnv::D2(e) => e,
            FootstepEnv::D3(e) => e.as_ref(),
        }
    }

    fn inner_mut(&mut self) -> &mut dyn ScenarioEnv {
        match self {
            FootstepEnv::D2(e) => e,
            FootstepEnv::D3(e) => e.as_mut(),
        }
    }
}

impl Env for FootstepEnv {
    fn spec(&self) -> &EnvSpec {
        self.inner().spec()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        self.inner_mut().reset(seed, obs)
    }
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<Transition, EnvError> {
        self.inner_mut().step(action, obs)
    }
    fn save_state(&self) -> Option<serde_json::Value> {
        self.inner().save_state()
    }
    fn load_state(&mut self, state: serde_json::Value) -> Result<(), EnvError> {
        self.inner_mut().load_state(state)
    }
}

impl ScenarioEnv for FootstepEnv {
    fn reset_to(&mut self, scenario: Scenario, seed: u64, obs: &mut [f32]) -> Result<(), EnvError> {
        self.inner_mut().reset_to(scenario, seed, obs)
    }
    fn task(&self) -> &FootstepTask {
        self.inner().task()
    }
    fn pose(&self) -> Pose2 {
        self.inner().pose()
    }
    fn feet(&self) -> Feet {
        self.inner().feet()
    }
    fn last_reward_terms(&self) -> RewardTerms {
        self.inner().last_reward_terms()
    }
    fn touched_obstacle(&self) -> bool {
        self.inner().touched_obstacle()
    }
}

impl Env for AnyEnv {
    fn spec(&self) -> &EnvSpec {
        match self {
            AnyEnv::Footstep(e) => e.spec(),
            AnyEnv::Pendulum(e) => e.spec(),
        }
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        match self {
            AnyEnv::Footstep(e) => e.reset(seed, obs),
            AnyEnv::Pendulum(e) => e.reset(seed, obs),
        }
    }
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<Transition, EnvError> {
        match self {
            AnyEnv::Footstep(e) => e.step(action, obs),
            AnyEnv::Pendulum(e) => e.step(action, obs),
        }
    }
    fn save_state(&self) -> Option<serde_json::Value> {
        match self {
            AnyEnv::Footstep(e) => e.save_state(),
            AnyEnv::Pendulum(e) => e.save_state(),
        }
    }
    fn load_state(&mut self, state: serde_json::Value) -> Result<(), EnvError> {
        match self {
            AnyEnv::Footstep(e) => e.load_state(state),
            AnyEnv::Pendulum(e) => e.load_state(state),
        }
    }
}

#[cfg(test)]
mod tests;
