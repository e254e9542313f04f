//! The footstep task shared by the 2D and the 3D environment: observation, reward, termination
//! and localization noise (spec §2–§4, thesis §5.1, §5.2, §5.5, §6.1).
//!
//! The robot model (geometric feet in 2D, the simulated robot in 3D) moves the robot and tells
//! the task its new navigation pose; the task does the rest, so both environments score and
//! observe a step in exactly the same way.

use super::rays::{NUM_RAYS, RAY_RANGE, cast_rays};
use super::route::{self, RouteOptions};
use super::scenario::{ObstacleLayout, ROBOT_RADIUS, Scenario};
use super::shield::{self, ShieldOptions};
use crate::api::{BoxSpace, Outcome, Transition};
use crate::seeding::EnvRng;
use nav::Route;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use walk::{Feet, FootstepGeometry, Pose2, wrap_angle};

/// Dimension of one action: two footsteps of (x, y, θ) (spec §1).
pub const ACTION_DIM: usize = 6;
/// Observation values without obstacles (spec §3).
pub const BASE_OBSERVATION_DIM: usize = 17;
/// Observation values with obstacles: the base plus 36 rays (spec §3).
pub const OBSTACLE_OBSERVATION_DIM: usize = BASE_OBSERVATION_DIM + NUM_RAYS;
/// Episode length in training, after which an episode is truncated (spec §2).
pub const TRAINING_MAX_STEPS: u32 = 100;
/// Episode length in evaluation: 100 s of walking at T = 0.5093 s per double step (spec §8).
pub const EVALUATION_MAX_STEPS: u32 = 196;
/// Duration of one environment step, a double step: 1 / 1.9633 Hz, the walking engine's
/// cycle frequency in the 2022 Wolfgang simulator set (spec §1) [s].
pub const DOUBLE_STEP_PERIOD: f64 = 1.0 / 1.9633;
/// The success bonus counts the steps left of this horizon (spec §4).
pub const SUCCESS_BONUS_HORIZON: u32 = 100;
/// Success: closer than this to the goal position [m] (spec §2)…
pub const SUCCESS_DISTANCE: f64 = 0.05;
/// …and closer than this to the goal heading [rad] (10°, spec §2).
pub const SUCCESS_ANGLE: f64 = 10.0 * std::f64::consts::PI / 180.0;
/// Standard deviations of the localization noise (x, y, θ) in the robot frame (spec §3, thesis §6.1).
pub const NOISE_SIGMA: [f64; 3] = [0.05, 0.03, 0.07];
/// Within this distance of the goal the orientation reward is 1 (spec §4) [m].
pub const ORIENTATION_REWARD_RADIUS: f64 = 0.1;

/// The weights of the reward terms (spec §4, thesis §5.5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RewardWeights {
    /// s_d, distance.
    pub distance: f64,
    /// s_a, angle.
    pub angle: f64,
    /// s_o, orientation.
    pub orientation: f64,
    /// s_obs, obstacle.
    pub obstacle: f64,
    /// s_c, continuity.
    pub continuity: f64,
}

impl RewardWeights {
    /// The weights without obstacles (thesis §5.5).
    pub const WITHOUT_OBSTACLES: RewardWeights = RewardWeights {
        distance: 0.3,
        angle: 0.3,
        orientation: 0.2,
        obstacle: 0.0,
        continuity: 0.2,
    };
    /// The weights with obstacles (thesis §5.5).
    pub const WITH_OBSTACLES: RewardWeights = RewardWeights {
        distance: 0.25,
        angle: 0.25,
        orientation: 0.15,
        obstacle: 0.2,
        continuity: 0.15,
    };
}

/// Each term of one step's reward, for logging and debugging (`cli replay`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RewardTerms {
    /// r_d = exp(−0.5·d).
    pub distance: f64,
    /// r_a = exp(−5·d)·exp(−|α|).
    pub angle: f64,
    /// r_o = exp(−|β|) if d ≥ 0.1, else 1.
    pub orientation: f64,
    /// r_obs = exp(−0.0015·(1/d_obs)²), 1 without robot obstacles.
    pub obstacle: f64,
    /// r_c = mean of exp(−3·|a_t − a_{t−1}|).
    pub continuity: f64,
    /// The success bonus: steps left of the 100-step horizon, 0 unless the goal was reached.
    pub bonus: f64,
    /// The penalty the robot model charged for the step ([`StepEvents::penalty`]; 0 unless
    /// a training option asks for one), subtracted.
    #[serde(default, skip_serializing_if = "crate::config::is_zero")]
    pub penalty: f64,
    /// The weighted sum plus the bonus, less the penalty: the step's reward.
    pub total: f64,
}

/// Options of the footstep task.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskConfig {
    /// Obstacles in sampled scenarios, rays in the observation, obstacle reward weights.
    pub obstacles: bool,
    /// Localization noise on the observed pose.
    pub noise: bool,
    /// Steps after which an episode is truncated.
    pub max_steps: u32,
    /// Hitting an obstacle ends the episode (the 2D rule; the 3D environment leaves it off).
    pub collision_terminates: bool,
    /// The points ahead on a global plan, after the rays (see [`route`]); none by default.
    #[serde(default)]
    pub route: Option<RouteOptions>,
    /// How sampled scenarios place their obstacles (thesis §5.1's if none).
    #[serde(default)]
    pub layout: Option<ObstacleLayout>,
    /// A training aid: with `collision_terminates`, a torso closer than
    /// [`ROBOT_RADIUS`] + this margin [m] to an obstacle's surface is a collision, so that
    /// the policy learns to keep clear of the thesis' rule. A circle near the goal gets less
    /// margin, so that the success disc stays free: the ball, 0.13 m from its goal, none.
    /// 0 (the thesis' rule) by default and in every evaluation.
    #[serde(default)]
    pub collision_margin: f64,
    /// The safety layer between the policy and the robot (see [`shield`]); none by default.
    #[serde(default)]
    pub shield: Option<ShieldOptions>,
}

impl TaskConfig {
    /// The training configuration: 100-step episodes, collisions terminate.
    pub fn new(obstacles: bool, noise: bool) -> Self {
        TaskConfig {
            obstacles,
            noise,
            max_steps: TRAINING_MAX_STEPS,
            collision_terminates: true,
            route: None,
            layout: None,
            collision_margin: 0.0,
            shield: None,
        }
    }

    /// Dimension of the observation: 17, or 53 with obstacles, plus two per route point.
    pub fn observation_dim(&self) -> usize {
        let base = if self.obstacles {
            OBSTACLE_OBSERVATION_DIM
        } else {
            BASE_OBSERVATION_DIM
        };
        base + self.route.map_or(0, |r| r.observation_dim())
    }

    /// What each observation value is, in order (spec §3), for exports and logs.
    pub fn observation_labels(&self) -> Vec<String> {
        let mut labels: Vec<String> = [
            "tanh(goal distance)",
            "sin(goal heading - robot heading)",
            "cos(goal heading - robot heading)",
            "sin(goal bearing - robot heading)",
            "cos(goal bearing - robot heading)",
        ]
        .map(String::from)
        .into();
        for name in ["previous action", "action before"] {
            for foot in ["left", "right"] {
                for part in ["x", "y", "theta"] {
                    labels.push(format!("{name} {foot} {part}"));
                }
            }
        }
        if self.obstacles {
            labels.extend((0..NUM_RAYS).map(|i| format!("tanh(ray {} deg)", i * 10)));
        }
        if let Some(route) = &self.route {
            labels.extend(route.labels());
        }
        labels
    }

    /// Bounds of the observation vector.
    pub fn observation_space(&self) -> BoxSpace {
        let mut space = BoxSpace::uniform(self.observation_dim(), -1.0, 1.0);
        space.low[0] = 0.0;
        if self.obstacles {
            for low in &mut space.low[BASE_OBSERVATION_DIM..OBSTACLE_OBSERVATION_DIM] {
                *low = 0.0;
            }
        }
        space
    }

    /// The reward weights for this configuration.
    pub fn weights(&self) -> RewardWeights {
        if self.obstacles {
            RewardWeights::WITH_OBSTACLES
        } else {
            RewardWeights::WITHOUT_OBSTACLES
        }
    }
}

/// What the robot model reports about a step besides the new pose.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepEvents {
    /// The robot fell (3D only).
    pub fell: bool,
    /// The simulation blew up (3D only).
    pub blew_up: bool,
    /// The robot model detected a collision that ends the episode (3D: touching the ball
    /// with `terminate_on_ball_contact`), whatever the geometric collision rule says.
    pub collision: bool,
    /// A penalty the robot model charges for the step, subtracted from its reward (3D: for
    /// pushing on obstacles, with `contact_penalty`, and for falling, with `fall_penalty`);
    /// 0 otherwise.
    pub penalty: f64,
}

/// Distance d, relative heading α and bearing β of the goal seen from `pose` (spec §3).
pub fn goal_geometry(pose: &Pose2, goal: &Pose2) -> (f64, f64, f64) {
    let (dx, dy) = (goal.x - pose.x, goal.y - pose.y);
    let d = (dx * dx + dy * dy).sqrt();
    let alpha = wrap_angle(goal.theta - pose.theta);
    let beta = wrap_angle(dy.atan2(dx) - pose.theta);
    (d, alpha, beta)
}

/// The state of one episode of the footstep task (serialisable, for checkpoints).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FootstepTask {
    config: TaskConfig,
    scenario: Scenario,
    steps: u32,
    previous_action: [f64; ACTION_DIM],
    action_before: [f64; ACTION_DIM],
    last_terms: RewardTerms,
    goal_sin_cos: (f64, f64),
    observed: Pose2,
    rng: EnvRng,
    /// The global plan the route observation follows (none without one, or before the first
    /// observation of an episode).
    #[serde(default)]
    route: Option<Route>,
}

impl FootstepTask {
    /// A task with an empty scenario and a generator seeded with 0, until the first reset.
    pub fn new(config: TaskConfig) -> Self {
        FootstepTask {
            config,
            scenario: Scenario::open(Pose2::IDENTITY),
            steps: 0,
            previous_action: [0.0; ACTION_DIM],
            action_before: [0.0; ACTION_DIM],
            last_terms: RewardTerms::default(),
            goal_sin_cos: (0.0, 1.0),
            observed: Pose2::IDENTITY,
            rng: EnvRng::seed_from_u64(0),
            route: None,
        }
    }

    /// The task's options.
    pub fn config(&self) -> &TaskConfig {
        &self.config
    }

    /// The current scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Steps taken in this episode.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// The terms of the last step's reward.
    pub fn last_reward_terms(&self) -> &RewardTerms {
        &self.last_terms
    }

    /// The pose the last observation was computed from: the true pose, or with noise the
    /// robot's noisy estimate of it (what a classical planner on the robot would use).
    pub fn observed_pose(&self) -> Pose2 {
        self.observed
    }

    /// Reseeds the task's generator (scenario sampling and noise).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = EnvRng::seed_from_u64(seed);
    }

    /// Samples the next scenario from the task's generator.
    pub fn sample_scenario(&mut self) -> Scenario {
        let layout = self.config.layout.unwrap_or_default();
        Scenario::sample_laid_out(&mut self.rng, self.config.obstacles.then_some(&layout))
    }

    /// Starts an episode in `scenario` with the robot at `pose`; writes the first observation.
    pub fn begin(&mut self, scenario: Scenario, pose: &Pose2, obs: &mut [f32]) {
        self.goal_sin_cos = scenario.goal.theta.sin_cos();
        self.scenario = scenario;
        self.steps = 0;
        self.previous_action = [0.0; ACTION_DIM];
        self.action_before = [0.0; ACTION_DIM];
        self.last_terms = RewardTerms::default();
        self.route = None;
        self.observe(pose, obs);
    }

    /// Scores the step that took the robot to `pose` with the (clipped) `action`, decides
    /// whether the episode ends, and writes the next observation.
    pub fn step(
        &mut self,
        pose: &Pose2,
        action: &[f64; ACTION_DIM],
        events: StepEvents,
        obs: &mut [f32],
    ) -> Transition {
        self.steps += 1;
        let (d, alpha, beta) = goal_geometry(pose, &self.scenario.goal);
        // Distances to the nearest robot obstacle's surface (d_obs) and to the ball's.
        let d_obs = self
            .scenario
            .obstacles
            .iter()
            .map(|c| c.surface_distance(pose.x, pose.y))
            .fold(f64::INFINITY, f64::min);
        let d_ball = self
            .scenario
            .ball
            .map_or(f64::INFINITY, |b| b.surface_distance(pose.x, pose.y));
        let collided = events.collision
            || (self.config.collision_terminates && self.collides(pose, d_obs.min(d_ball)));
        let reached = d < SUCCESS_DISTANCE && alpha.abs() < SUCCESS_ANGLE;
        // spec §2: a fall or a collision is checked before success (a blow-up first of all).
        let outcome = if events.blew_up {
            Some(Outcome::BlowUp)
        } else if events.fell {
            Some(Outcome::Fall)
        } else if collided {
            Some(Outcome::Collision)
        } else if reached {
            Some(Outcome::Success)
        } else if self.steps >= self.config.max_steps {
            Some(Outcome::Timeout)
        } else {
            None
        };
        let success = outcome == Some(Outcome::Success);
        let mut terms = self.reward(d, alpha, beta, d_obs, action, success);
        terms.penalty = events.penalty;
        terms.total -= events.penalty;
        self.last_terms = terms;
        self.action_before = self.previous_action;
        self.previous_action = *action;
        self.observe(pose, obs);
        Transition::new(self.last_terms.total as f32, outcome)
    }

    /// Whether the torso at `pose`, `nearest` from the nearest surface, has hit an obstacle
    /// or the ball: closer than the thesis' [`ROBOT_RADIUS`] (spec §2), or with a training
    /// margin, closer than the radius widened by it as far as the goal allows, so that the
    /// whole success disc round the goal stays free (the ball keeps the thesis' radius).
    fn collides(&self, pose: &Pose2, nearest: f64) -> bool {
        let margin = self.config.collision_margin;
        if margin <= 0.0 {
            return nearest < ROBOT_RADIUS;
        }
        let goal = &self.scenario.goal;
        self.scenario.circles().any(|c| {
            let radius = (c.surface_distance(goal.x, goal.y) - SUCCESS_DISTANCE)
                .clamp(ROBOT_RADIUS, ROBOT_RADIUS + margin);
            c.surface_distance(pose.x, pose.y) < radius
        })
    }

    /// The step to send for the policy's `proposed` one: itself without a shield, else the
    /// shield's choice ([`shield::filter`]) by the rays cast from the robot's true `pose`
    /// (as the observation's are), predicting each step's motion by `geometry` from `feet`.
    pub fn shield(
        &self,
        pose: &Pose2,
        feet: &Feet,
        geometry: &FootstepGeometry,
        proposed: &[f64; ACTION_DIM],
    ) -> [f64; ACTION_DIM] {
        let Some(options) = &self.config.shield else {
            return *proposed;
        };
        let mut rays = [0.0; NUM_RAYS];
        cast_rays(pose, self.scenario.circles(), &mut rays);
        shield::filter(options, &rays, proposed, geometry, feet)
    }

    /// The reward of spec §4 (thesis §5.5).
    fn reward(
        &self,
        d: f64,
        alpha: f64,
        beta: f64,
        d_obs: f64,
        action: &[f64; ACTION_DIM],
        success: bool,
    ) -> RewardTerms {
        let w = self.config.weights();
        let distance = (-0.5 * d).exp();
        let angle = (-5.0 * d - alpha.abs()).exp();
        let orientation = if d >= ORIENTATION_REWARD_RADIUS {
            (-beta.abs()).exp()
        } else {
            1.0
        };
        let obstacle = if d_obs > 0.0 {
            (-0.0015 * (1.0 / d_obs).powi(2)).exp()
        } else {
            0.0
        };
        let continuity = action
            .iter()
            .zip(&self.previous_action)
            .map(|(a, p)| (-3.0 * (a - p).abs()).exp())
            .sum::<f64>()
            / ACTION_DIM as f64;
        let bonus = if success {
            f64::from(SUCCESS_BONUS_HORIZON.saturating_sub(self.steps))
        } else {
            0.0
        };
        let total = w.distance * distance
            + w.angle * angle
            + w.orientation * orientation
            + w.obstacle * obstacle
            + w.continuity * continuity
            + bonus;
        RewardTerms {
            distance,
            angle,
            orientation,
            obstacle,
            continuity,
            bonus,
            penalty: 0.0,
            total,
        }
    }

    /// The pose the robot believes it has: with noise, `pose ∘ (n_x, n_y, n_θ)` with
    /// n ~ N(0, σ) drawn anew each call, in the robot frame (spec §3, thesis §6.1).
    fn sample_observed_pose(&mut self, pose: &Pose2) -> Pose2 {
        if !self.config.noise {
            return *pose;
        }
        let n: [f64; 3] =
            std::array::from_fn(|i| NOISE_SIGMA[i] * self.rng.sample::<f64, _>(StandardNormal));
        pose.compose(&Pose2::new(n[0], n[1], n[2]))
    }

    /// Writes the observation of spec §3 for the robot at `pose` (the true pose).
    fn observe(&mut self, pose: &Pose2, obs: &mut [f32]) {
        let seen = self.sample_observed_pose(pose);
        self.observed = seen;
        let goal = &self.scenario.goal;
        // sin/cos of α = goal θ − θ and β = bearing − θ by rotating into the robot frame,
        // which is the same as sin/cos of the wrapped angles without any atan2.
        let (s, c) = seen.theta.sin_cos();
        let (sg, cg) = self.goal_sin_cos;
        let (sa, ca) = (sg * c - cg * s, cg * c + sg * s);
        let (dx, dy) = (goal.x - seen.x, goal.y - seen.y);
        let d = (dx * dx + dy * dy).sqrt();
        // At d = 0 the bearing is atan2(0, 0) = 0, so β = −θ.
        let (sb, cb) = if d > 0.0 {
            ((dy * c - dx * s) / d, (dx * c + dy * s) / d)
        } else {
            (-s, c)
        };
        let head = [d.tanh(), sa, ca, sb, cb];
        for (o, v) in obs[..5].iter_mut().zip(head) {
            *o = v as f32;
        }
        for (o, v) in obs[5..11].iter_mut().zip(&self.previous_action) {
            *o = *v as f32;
        }
        for (o, v) in obs[11..17].iter_mut().zip(&self.action_before) {
            *o = *v as f32;
        }
        if self.config.obstacles {
            let mut rays = [0.0; NUM_RAYS];
            cast_rays(pose, self.scenario.circles(), &mut rays);
            let miss = (RAY_RANGE).tanh();
            for (o, r) in obs[BASE_OBSERVATION_DIM..].iter_mut().zip(rays) {
                *o = if r == RAY_RANGE { miss } else { r.tanh() };
            }
        }
        if let Some(options) = &self.config.route {
            let end = self.config.observation_dim();
            let out = &mut obs[end - options.observation_dim()..end];
            route::observe(options, &self.scenario, &mut self.route, &seen, out);
        }
    }
}

#[cfg(test)]
mod tests;
