//! Tests of the footstep task: observation, reward terms, termination, noise.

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
    // A blow-up is its own outcome, whatever else the step reports.
    let t = task.step(
        &Pose2::IDENTITY,
        &[0.0; 6],
        StepEvents {
            fell: true,
            blew_up: true,
            ..StepEvents::default()
        },
        &mut obs,
    );
    assert_eq!(t.outcome, Some(Outcome::BlowUp));
    assert!(t.terminated && !t.truncated);
}

#[test]
fn a_collision_margin_widens_the_radius_as_far_as_the_goal_allows() {
    // One obstacle whose surface is 0.5 m ahead of the start; the goal far to the side.
    let obstacle = Circle {
        x: 1.0,
        y: 0.0,
        radius: 0.5,
    };
    let outcome = |margin: f64, goal: Pose2, x: f64| {
        let config = TaskConfig {
            collision_margin: margin,
            ..TaskConfig::new(true, false)
        };
        let mut task = FootstepTask::new(config);
        let mut obs = vec![0.0; config.observation_dim()];
        let scenario = Scenario {
            obstacles: vec![obstacle],
            ..Scenario::open(goal)
        };
        task.begin(scenario, &Pose2::IDENTITY, &mut obs);
        let pose = Pose2::new(x, 0.0, 0.0);
        task.step(&pose, &[0.0; 6], StepEvents::default(), &mut obs)
            .outcome
    };
    let far_goal = Pose2::new(0.0, 3.0, 0.0);
    // 0.11 m from the surface: clear by the thesis' rule, a collision with a 0.02 m margin;
    // 0.13 m is clear with it.
    assert_eq!(outcome(0.0, far_goal, 0.39), None);
    assert_eq!(outcome(0.02, far_goal, 0.39), Some(Outcome::Collision));
    assert_eq!(outcome(0.02, far_goal, 0.37), None);
    // A goal 0.16 m from the surface leaves 0.01 m of margin, so that every pose within
    // 0.05 m of the goal stays clear: 0.115 m from the surface, the goal is reached.
    let near_goal = Pose2::new(0.34, 0.0, 0.0);
    assert_eq!(outcome(0.02, near_goal, 0.385), Some(Outcome::Success));
    assert_eq!(outcome(0.02, near_goal, 0.395), Some(Outcome::Collision));
    assert_eq!(outcome(0.0, near_goal, 0.395), None);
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
    let (mut clean, mut clean_obs) = self::task(false, Scenario::open(Pose2::new(1.0, 0.0, 0.0)));
    task.step(&Pose2::IDENTITY, &A, StepEvents::default(), &mut obs);
    clean.step(&Pose2::IDENTITY, &A, StepEvents::default(), &mut clean_obs);
    assert_eq!(task.last_reward_terms(), clean.last_reward_terms());
    assert_ne!(obs[..5], clean_obs[..5]);
    assert_eq!(obs[5..], clean_obs[5..]);
}

#[test]
fn the_route_comes_after_the_rays_and_survives_a_save_and_load() {
    use crate::api::Env;
    use crate::footstep2d::Footstep2d;
    let config = crate::footstep2d::Footstep2dConfig {
        task: TaskConfig {
            route: Some(RouteOptions::default()),
            ..TaskConfig::new(true, true)
        },
        options: Default::default(),
    };
    let mut env = Footstep2d::new(config);
    let dim = env.spec().observation.dim();
    assert_eq!(dim, OBSTACLE_OBSERVATION_DIM + 8);
    let labels = config.task.observation_labels();
    assert_eq!(labels.len(), dim);
    assert_eq!(labels[OBSTACLE_OBSERVATION_DIM], "tanh(route x at +0.25 m)");
    let mut obs = vec![0.0; dim];
    env.reset(Some(3), &mut obs).unwrap();
    // The first route point is 0.25 m along the plan from the start: within tanh(0.25 + noise).
    let first = (
        obs[OBSTACLE_OBSERVATION_DIM],
        obs[OBSTACLE_OBSERVATION_DIM + 1],
    );
    let reach = f64::from(first.0).atanh().hypot(f64::from(first.1).atanh());
    assert!(reach > 0.05 && reach < 0.5, "{first:?}");
    let action = [0.3f32, 0.1, 0.0, 0.3, -0.1, 0.0];
    env.step(&action, &mut obs).unwrap();
    let saved = env.save_state().unwrap();
    let (mut a, mut b) = (obs.clone(), obs.clone());
    let mut copy = Footstep2d::new(config);
    copy.load_state(saved).unwrap();
    for _ in 0..5 {
        let ta = env.step(&action, &mut a).unwrap();
        let tb = copy.step(&action, &mut b).unwrap();
        assert_eq!((a.clone(), ta), (b.clone(), tb));
    }
}
