//! The footstep task shared by the 2D and the 3D environment: observation, reward, termination
//! and localization noise (SPEC §2–§4, thesis §5.1, §5.2, §5.5, §6.1).
//!
//! The robot model (geometric feet in 2D, the simulated robot in 3D) moves the robot and tells
//! the task its new navigation pose; the task does the rest, so both environments score and
//! observe a step in exactly the same way.

use super::rays::{NUM_RAYS, RAY_RANGE, cast_rays};
use super::scenario::{ROBOT_RADIUS, Scenario};
use crate::api::{BoxSpace, Outcome, Transition};
use crate::seeding::EnvRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use walk::{Pose2, wrap_angle};

/// Dimension of one action: two footsteps of (x, y, θ) (SPEC §1).
pub const ACTION_DIM: usize = 6;
/// Observation values without obstacles (SPEC §3).
pub const BASE_OBSERVATION_DIM: usize = 17;
/// Observation values with obstacles: the base plus 36 rays (SPEC §3).
pub const OBSTACLE_OBSERVATION_DIM: usize = BASE_OBSERVATION_DIM + NUM_RAYS;
/// Episode length in training, after which an episode is truncated (SPEC §2).
pub const TRAINING_MAX_STEPS: u32 = 100;
/// Episode length in evaluation: 100 s of walking at T = 0.5093 s per double step (SPEC §8).
pub const EVALUATION_MAX_STEPS: u32 = 196;
/// Duration of one environment step, a double step: 1 / 1.9633 Hz, the walking engine's
/// cycle frequency in the 2022 Wolfgang simulator set (SPEC §1) [s].
pub const DOUBLE_STEP_PERIOD: f64 = 1.0 / 1.9633;
/// The success bonus counts the steps left of this horizon (SPEC §4).
pub const SUCCESS_BONUS_HORIZON: u32 = 100;
/// Success: closer than this to the goal position [m] (SPEC §2)…
pub const SUCCESS_DISTANCE: f64 = 0.05;
/// …and closer than this to the goal heading [rad] (10°, SPEC §2).
pub const SUCCESS_ANGLE: f64 = 10.0 * std::f64::consts::PI / 180.0;
/// Standard deviations of the localization noise (x, y, θ) in the robot frame (SPEC §3, §6.1).
pub const NOISE_SIGMA: [f64; 3] = [0.05, 0.03, 0.07];
/// Within this distance of the goal the orientation reward is 1 (SPEC §4) [m].
pub const ORIENTATION_REWARD_RADIUS: f64 = 0.1;

/// The weights of the reward terms (SPEC §4, thesis §5.5).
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
    /// The weighted sum plus the bonus: the step's reward.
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
}

impl TaskConfig {
    /// The training configuration: 100-step episodes, collisions terminate.
    pub fn new(obstacles: bool, noise: bool) -> Self {
        TaskConfig {
            obstacles,
            noise,
            max_steps: TRAINING_MAX_STEPS,
            collision_terminates: true,
        }
    }

    /// Dimension of the observation: 17, or 53 with obstacles.
    pub fn observation_dim(&self) -> usize {
        if self.obstacles {
            OBSTACLE_OBSERVATION_DIM
        } else {
            BASE_OBSERVATION_DIM
        }
    }

    /// What each observation value is, in order (SPEC §3), for exports and logs.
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
        labels
    }

    /// Bounds of the observation vector.
    pub fn observation_space(&self) -> BoxSpace {
        let mut space = BoxSpace::uniform(self.observation_dim(), -1.0, 1.0);
        space.low[0] = 0.0;
        for low in &mut space.low[BASE_OBSERVATION_DIM..] {
            *low = 0.0;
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
    /// The robot model detected a collision that ends the episode (3D: touching the ball
    /// with `terminate_on_ball_contact`), whatever the geometric collision rule says.
    pub collision: bool,
}

/// Distance d, relative heading α and bearing β of the goal seen from `pose` (SPEC §3).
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
        Scenario::sample(&mut self.rng, self.config.obstacles)
    }

    /// Starts an episode in `scenario` with the robot at `pose`; writes the first observation.
    pub fn begin(&mut self, scenario: Scenario, pose: &Pose2, obs: &mut [f32]) {
        self.goal_sin_cos = scenario.goal.theta.sin_cos();
        self.scenario = scenario;
        self.steps = 0;
        self.previous_action = [0.0; ACTION_DIM];
        self.action_before = [0.0; ACTION_DIM];
        self.last_terms = RewardTerms::default();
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
            || (self.config.collision_terminates && d_obs.min(d_ball) < ROBOT_RADIUS);
        let reached = d < SUCCESS_DISTANCE && alpha.abs() < SUCCESS_ANGLE;
        // SPEC §2: a fall or a collision is checked before success.
        let outcome = if events.fell {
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
        self.last_terms = self.reward(d, alpha, beta, d_obs, action, success);
        self.action_before = self.previous_action;
        self.previous_action = *action;
        self.observe(pose, obs);
        Transition::new(self.last_terms.total as f32, outcome)
    }

    /// The reward of SPEC §4 (thesis §5.5).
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
            total,
        }
    }

    /// The pose the robot believes it has: with noise, `pose ∘ (n_x, n_y, n_θ)` with
    /// n ~ N(0, σ) drawn anew each call, in the robot frame (SPEC §3, thesis §6.1).
    fn sample_observed_pose(&mut self, pose: &Pose2) -> Pose2 {
        if !self.config.noise {
            return *pose;
        }
        let n: [f64; 3] =
            std::array::from_fn(|i| NOISE_SIGMA[i] * self.rng.sample::<f64, _>(StandardNormal));
        pose.compose(&Pose2::new(n[0], n[1], n[2]))
    }

    /// Writes the observation of SPEC §3 for the robot at `pose` (the true pose).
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::footstep::scenario::Circle;
    use std::f64::consts::{FRAC_PI_2, PI};

    const EPS: f64 = 1e-12;

    fn task(obstacles: bool, scenario: Scenario) -> (FootstepTask, Vec<f32>) {
        let config = TaskConfig::new(obstacles, false);
        let mut task = FootstepTask::new(config);
        let mut obs = vec![0.0; config.observation_dim()];
        task.begin(scenario, &Pose2::IDENTITY, &mut obs);
        (task, obs)
    }

    const A: [f64; 6] = [0.5, -0.2, 0.1, 1.0, 0.0, -0.4];

    #[test]
    fn every_reward_term_matches_the_hand_computed_value() {
        // Goal 1 m ahead with heading 90°: d = 1, α = π/2, β = 0.
        let (mut task, mut obs) = task(false, Scenario::open(Pose2::new(1.0, 0.0, FRAC_PI_2)));
        let t = task.step(&Pose2::IDENTITY, &A, StepEvents::default(), &mut obs);
        let r = *task.last_reward_terms();
        assert!((r.distance - (-0.5f64).exp()).abs() < EPS);
        assert!((r.angle - (-5.0f64).exp() * (-FRAC_PI_2).exp()).abs() < EPS);
        assert!((r.orientation - 1.0).abs() < EPS);
        assert_eq!(r.obstacle, 1.0); // no robot obstacles
        let rc = A.iter().map(|a| (-3.0 * a.abs()).exp()).sum::<f64>() / 6.0;
        assert!((r.continuity - rc).abs() < EPS);
        assert_eq!(r.bonus, 0.0);
        let total = 0.3 * r.distance + 0.3 * r.angle + 0.2 * r.orientation + 0.2 * rc;
        assert!((r.total - total).abs() < EPS);
        assert_eq!(t.reward, total as f32);
        assert_eq!(t.outcome, None);
        // Second step: continuity compares with the first action; bearing β = −90° now.
        let pose = Pose2::new(1.0, 1.0, 0.0);
        task.step(&pose, &[0.5; 6], StepEvents::default(), &mut obs);
        let r = *task.last_reward_terms();
        let rc = A
            .iter()
            .map(|a| (-3.0 * (0.5 - a).abs()).exp())
            .sum::<f64>()
            / 6.0;
        assert!((r.continuity - rc).abs() < EPS);
        assert!((r.orientation - (-FRAC_PI_2).exp()).abs() < EPS);
    }

    #[test]
    fn orientation_reward_is_one_near_the_goal() {
        let (mut task, mut obs) = task(false, Scenario::open(Pose2::new(0.0, 0.09, 0.0)));
        task.step(&Pose2::IDENTITY, &[0.0; 6], StepEvents::default(), &mut obs);
        assert_eq!(task.last_reward_terms().orientation, 1.0); // β = 90° but d = 0.09 < 0.1
    }

    #[test]
    fn obstacle_reward_uses_the_nearest_robot_obstacle_and_ignores_the_ball() {
        let scenario = Scenario {
            goal: Pose2::new(2.0, 0.0, 0.0),
            obstacles: vec![
                Circle {
                    x: 0.0,
                    y: 0.6,
                    radius: 0.2,
                },
                Circle {
                    x: -0.5,
                    y: 0.0,
                    radius: 0.2,
                },
            ],
            ball: Some(Circle {
                x: 0.0,
                y: -0.25,
                radius: 0.07,
            }),
        };
        let (mut task, mut obs) = task(true, scenario);
        let t = task.step(&Pose2::IDENTITY, &[0.0; 6], StepEvents::default(), &mut obs);
        let r = *task.last_reward_terms();
        assert!((r.obstacle - (-0.0015f64 / 0.09).exp()).abs() < EPS); // d_obs = 0.3, not the ball's 0.18
        let w = RewardWeights::WITH_OBSTACLES;
        let total = w.distance * r.distance
            + w.angle * r.angle
            + w.orientation * r.orientation
            + w.obstacle * r.obstacle
            + w.continuity * r.continuity;
        assert!((r.total - total).abs() < EPS);
        assert_eq!(t.outcome, None); // the ball is 0.18 away: no collision
    }

    #[test]
    fn success_needs_distance_and_angle_and_pays_the_remaining_steps() {
        let goal = Pose2::new(1.0, 0.0, 0.0);
        let (mut task, mut obs) = task(false, Scenario::open(goal));
        // Close but turned 11°: not yet.
        let t = task.step(
            &Pose2::new(0.97, 0.0, 11f64.to_radians()),
            &[0.0; 6],
            StepEvents::default(),
            &mut obs,
        );
        assert_eq!(t.outcome, None);
        // 0.049 away and turned 9°: success at step 2, bonus 100 − 2.
        let t = task.step(
            &Pose2::new(1.0, 0.049, -9f64.to_radians()),
            &[0.0; 6],
            StepEvents::default(),
            &mut obs,
        );
        assert_eq!(t.outcome, Some(Outcome::Success));
        assert!(t.terminated && !t.truncated);
        let r = task.last_reward_terms();
        assert_eq!(r.bonus, 98.0);
        assert!((f64::from(t.reward) - r.total).abs() < 1e-4 && r.total > 98.0);
    }

    #[test]
    fn collision_is_checked_before_success_and_timeout_truncates() {
        let goal = Pose2::new(1.0, 0.0, 0.0);
        let scenario = Scenario {
            obstacles: vec![Circle {
                x: 1.25,
                y: 0.0,
                radius: 0.16,
            }],
            ..Scenario::open(goal)
        };
        let (mut task, mut obs) = task(true, scenario);
        let t = task.step(
            &Pose2::new(1.0, 0.0, 0.0),
            &[0.0; 6],
            StepEvents::default(),
            &mut obs,
        );
        assert_eq!(t.outcome, Some(Outcome::Collision)); // 0.09 from the surface, and at the goal
        assert!(t.terminated && task.last_reward_terms().bonus == 0.0);

        let (mut task, mut obs) = self::task(false, Scenario::open(goal));
        for i in 1..=TRAINING_MAX_STEPS {
            let t = task.step(&Pose2::IDENTITY, &[0.0; 6], StepEvents::default(), &mut obs);
            assert_eq!(
                t.outcome,
                (i == TRAINING_MAX_STEPS).then_some(Outcome::Timeout)
            );
            assert_eq!(
                (t.terminated, t.truncated),
                (false, i == TRAINING_MAX_STEPS)
            );
        }
        let t = task.step(
            &Pose2::IDENTITY,
            &[0.0; 6],
            StepEvents {
                fell: true,
                ..StepEvents::default()
            },
            &mut obs,
        );
        assert_eq!(t.outcome, Some(Outcome::Fall));
    }

    #[test]
    fn observation_layout_for_a_known_pose() {
        let scenario = Scenario {
            goal: Pose2::new(1.0, 1.0, PI),
            obstacles: vec![Circle {
                x: 0.0,
                y: 2.0,
                radius: 0.5,
            }],
            ball: None,
        };
        let (mut task, mut obs) = task(true, scenario);
        assert_eq!(obs.len(), 53);
        assert!(obs[5..17].iter().all(|&v| v == 0.0)); // no history at the start
        task.step(
            &Pose2::new(1.0, 0.0, FRAC_PI_2),
            &A,
            StepEvents::default(),
            &mut obs,
        );
        let second = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        // Robot at (1, 0) facing +y: the goal is 1 m straight ahead (β = 0), α = π/2.
        task.step(
            &Pose2::new(1.0, 0.0, FRAC_PI_2),
            &second,
            StepEvents::default(),
            &mut obs,
        );
        let expect_head = [1f64.tanh(), 1.0, 0.0, 0.0, 1.0];
        for (o, e) in obs[..5].iter().zip(expect_head) {
            assert!((f64::from(*o) - e).abs() < 1e-7, "{:?}", &obs[..5]);
        }
        assert_eq!(obs[5..11], second.map(|v| v as f32));
        assert_eq!(obs[11..17], A.map(|v| v as f32));
        // Ray 0 looks along +y from (1, 0) and passes the circle at (0, 2) r 0.5 1 m off: a miss.
        // Ray 3 (30° left, world 120°) passes 0.134 m from its centre: a hit at t − √(r² − 0.134²).
        let (cx, cy) = (-1.0f64, 2.0f64);
        let (sin, cos) = (FRAC_PI_2 + 30f64.to_radians()).sin_cos();
        let t = cx * cos + cy * sin;
        let disc = 0.25 - (cx * cx + cy * cy - t * t);
        assert!(disc > 0.0);
        let expect = t - disc.sqrt();
        assert!(
            (f64::from(obs[17 + 3]) - expect.tanh()).abs() < 1e-6,
            "{} {}",
            obs[20],
            expect.tanh()
        );
        assert_eq!(obs[17], 5f64.tanh() as f32);
    }

    #[test]
    fn noise_is_gaussian_in_the_robot_frame_and_leaves_the_reward_alone() {
        let mut config = TaskConfig::new(false, true);
        config.max_steps = u32::MAX;
        let mut task = FootstepTask::new(config);
        task.reseed(3);
        let pose = Pose2::new(1.0, -2.0, FRAC_PI_2);
        let n = 40_000;
        let (mut sum, mut sq) = ([0.0f64; 3], [0.0f64; 3]);
        for _ in 0..n {
            let local = pose.to_local(&task.sample_observed_pose(&pose));
            for (k, v) in [local.x, local.y, local.theta].into_iter().enumerate() {
                sum[k] += v;
                sq[k] += v * v;
            }
        }
        for k in 0..3 {
            let mean = sum[k] / n as f64;
            let sd = (sq[k] / n as f64 - mean * mean).sqrt();
            assert!(
                mean.abs() < 3.0 * NOISE_SIGMA[k] / (n as f64).sqrt() * 1.5,
                "mean {k}: {mean}"
            );
            assert!((sd / NOISE_SIGMA[k] - 1.0).abs() < 0.02, "sd {k}: {sd}");
        }
        // Heading π/2: the robot's x noise (σ 0.05) shows up along the world's y axis.
        let world_dy: Vec<f64> = (0..n)
            .map(|_| task.sample_observed_pose(&pose).y - pose.y)
            .collect();
        let sd_y = (world_dy.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        assert!((sd_y / 0.05 - 1.0).abs() < 0.03, "{sd_y}");

        let mut obs = vec![0.0; 17];
        task.begin(
            Scenario::open(Pose2::new(1.0, 0.0, 0.0)),
            &Pose2::IDENTITY,
            &mut obs,
        );
        let (mut clean, mut clean_obs) =
            self::task(false, Scenario::open(Pose2::new(1.0, 0.0, 0.0)));
        task.step(&Pose2::IDENTITY, &A, StepEvents::default(), &mut obs);
        clean.step(&Pose2::IDENTITY, &A, StepEvents::default(), &mut clean_obs);
        assert_eq!(task.last_reward_terms(), clean.last_reward_terms());
        assert_ne!(obs[..5], clean_obs[..5]);
        assert_eq!(obs[5..], clean_obs[5..]);
    }
}
