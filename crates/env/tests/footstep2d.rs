//! `Footstep2d` and `VecEnv` through the public API: geometry, bad input, outcomes, determinism.

use env::footstep::{Circle, ShieldOptions};
use env::seeding::derive_seed;
use env::{Env, EnvError, Footstep2d, Footstep2dConfig, Outcome, Scenario, ScenarioEnv, VecEnv};
use rand::{RngExt, SeedableRng};
use walk::Pose2;

fn env_at(scenario: Scenario, obstacles: bool) -> (Footstep2d, Vec<f32>) {
    let mut env = Footstep2d::new(Footstep2dConfig::new(obstacles, false));
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset_to(scenario, 0, &mut obs).unwrap();
    (env, obs)
}

#[test]
fn a_full_forward_double_step_moves_the_robot_by_one_and_a_half_steps() {
    let (mut env, mut obs) = env_at(Scenario::open(Pose2::new(3.0, 0.0, 0.0)), false);
    env.step(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0], &mut obs).unwrap();
    let feet = env.feet();
    assert!((feet.left.x - 0.156).abs() < 1e-12 && (feet.right.x - 0.312).abs() < 1e-12);
    assert!((feet.left.y - 0.08995).abs() < 1e-12 && (feet.right.y + 0.08995).abs() < 1e-12);
    let pose = env.pose();
    assert!((pose.x - 0.234).abs() < 1e-12 && pose.y.abs() < 1e-12 && pose.theta == 0.0);
    assert!((f64::from(obs[0]) - (3.0f64 - 0.234).tanh()).abs() < 1e-6);
}

#[test]
fn out_of_range_actions_are_clipped_and_bad_ones_refused() {
    let goal = Scenario::open(Pose2::new(1.0, 1.0, 0.5));
    let (mut a, mut obs_a) = env_at(goal.clone(), false);
    let (mut b, mut obs_b) = env_at(goal, false);
    let ta = a
        .step(&[3.0, -7.0, 1.0, 0.5, 1e9, -1.0], &mut obs_a)
        .unwrap();
    let tb = b
        .step(&[1.0, -1.0, 1.0, 0.5, 1.0, -1.0], &mut obs_b)
        .unwrap();
    assert_eq!((ta, obs_a.clone()), (tb, obs_b));
    assert_eq!(obs_a[5..11], [1.0, -1.0, 1.0, 0.5, 1.0, -1.0]); // the history holds the clipped action

    let err = a.step(&[0.0; 5], &mut obs_a).unwrap_err();
    assert_eq!(
        err,
        EnvError::ActionLength {
            env: "footstep2d".into(),
            expected: 6,
            got: 5
        }
    );
    assert!(err.to_string().contains("6"), "{err}");
    let err = a
        .step(&[0.0, 0.0, f32::NAN, 0.0, 0.0, 0.0], &mut obs_a)
        .unwrap_err();
    assert!(
        matches!(err, EnvError::NonFiniteAction { index: 2, .. }),
        "{err}"
    );
    let mut short = vec![0.0; 10];
    assert!(matches!(
        a.step(&[0.0; 6], &mut short),
        Err(EnvError::ObservationLength {
            expected: 17,
            got: 10,
            ..
        })
    ));
}

/// A goal 1.5 m ahead behind an obstacle of radius 0.2 m at x = 0.45 m.
fn obstacle_ahead() -> Scenario {
    Scenario {
        obstacles: vec![Circle {
            x: 0.45,
            y: 0.0,
            radius: 0.2,
        }],
        ..Scenario::open(Pose2::new(1.5, 0.0, 0.0))
    }
}

#[test]
fn walking_into_an_obstacle_ends_in_collision_and_stepping_on_is_refused() {
    let (mut env, mut obs) = env_at(obstacle_ahead(), true);
    let t = env.step(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0], &mut obs).unwrap();
    // Robot centre at x = 0.234 is 0.016 from the obstacle surface (< 0.1).
    assert_eq!(t.outcome, Some(Outcome::Collision));
    assert!(t.terminated);
    assert_eq!(env.step(&[0.0; 6], &mut obs), Err(EnvError::EpisodeOver));
}

#[test]
fn the_shield_shortens_the_step_into_an_obstacle_and_the_history_holds_the_sent_step() {
    let mut config = Footstep2dConfig::new(true, false);
    config.task.shield = Some(ShieldOptions::default());
    let mut env = Footstep2d::new(config);
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset_to(obstacle_ahead(), 0, &mut obs).unwrap();
    let full = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    let t = env.step(&full, &mut obs).unwrap();
    // The same step without the shield collides (above); with it the robot stops short.
    assert_eq!(t.outcome, None);
    let pose = env.pose();
    assert!(pose.x > 0.0 && 0.45 - 0.2 - pose.x >= 0.1, "{pose:?}");
    let sent = &obs[5..11];
    assert!(
        sent[0] > 0.0 && sent[0] < 1.0 && sent[0] == sent[3],
        "{sent:?}"
    );
    // Far from the obstacle, a step goes through unchanged.
    let (mut free, mut free_obs) = env_at(Scenario::open(Pose2::new(1.5, 0.0, 0.0)), true);
    free.step(&full, &mut free_obs).unwrap();
    assert_eq!(free_obs[5..11], [1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
}

#[test]
fn a_reachable_goal_is_reached_with_the_bonus() {
    let (mut env, mut obs) = env_at(Scenario::open(Pose2::new(0.234, 0.0, 0.0)), false);
    let t = env.step(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0], &mut obs).unwrap();
    assert_eq!(t.outcome, Some(Outcome::Success));
    assert_eq!(env.last_reward_terms().bonus, 99.0);
}

#[test]
fn foot_collision_clamp_keeps_the_feet_apart() {
    let mut config = Footstep2dConfig::new(false, false);
    config.options.foot_collision = true;
    let mut env = Footstep2d::new(config);
    let mut obs = vec![0.0; 17];
    env.reset_to(Scenario::open(Pose2::new(2.0, 0.0, 0.0)), 0, &mut obs)
        .unwrap();
    env.step(&[0.0, -1.0, 0.0, 0.0, 1.0, 0.0], &mut obs)
        .unwrap(); // both feet step inwards
    let feet = env.feet();
    assert!(
        (feet.left.y - feet.right.y - 0.12).abs() < 1e-12,
        "{feet:?}"
    );
}

/// Steps environments one by one with the same seeds and auto-reset as `VecEnv`.
fn sequential_rollout(
    config: Footstep2dConfig,
    n: usize,
    seed: u64,
    actions: &[Vec<f32>],
) -> Vec<(Vec<f32>, Vec<f32>)> {
    let mut envs: Vec<Footstep2d> = (0..n).map(|_| Footstep2d::new(config)).collect();
    let dim = envs[0].spec().observation.dim();
    let mut obs = vec![vec![0.0; dim]; n];
    for (i, (e, o)) in envs.iter_mut().zip(&mut obs).enumerate() {
        e.reset(Some(derive_seed(seed, i as u64)), o).unwrap();
    }
    let mut out = Vec::new();
    for step_actions in actions {
        let mut rewards = Vec::new();
        for (i, (e, o)) in envs.iter_mut().zip(&mut obs).enumerate() {
            let t = e.step(&step_actions[i * 6..(i + 1) * 6], o).unwrap();
            rewards.push(t.reward);
            if t.done() {
                e.reset(None, o).unwrap();
            }
        }
        out.push((obs.concat(), rewards));
    }
    out
}

fn vec_rollout(
    config: Footstep2dConfig,
    n: usize,
    seed: u64,
    threads: usize,
    actions: &[Vec<f32>],
) -> Vec<(Vec<f32>, Vec<f32>)> {
    let envs = (0..n).map(|_| Footstep2d::new(config)).collect();
    let mut venv = VecEnv::new(envs, seed)
        .unwrap()
        .with_threads(threads)
        .unwrap();
    actions
        .iter()
        .map(|a| {
            venv.step(a).unwrap();
            (
                venv.observations().to_vec(),
                venv.transitions().map(|t| t.reward).collect(),
            )
        })
        .collect()
}

#[test]
fn vec_env_is_bit_identical_to_sequential_stepping_for_any_thread_count() {
    let n = 7;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    let actions: Vec<Vec<f32>> = (0..300)
        .map(|_| (0..n * 6).map(|_| rng.random_range(-1.2..1.2)).collect())
        .collect();
    for config in [
        Footstep2dConfig::new(false, false),
        Footstep2dConfig::new(true, true),
    ] {
        let reference = sequential_rollout(config, n, 42, &actions);
        for threads in [1, 2, 3] {
            assert!(
                vec_rollout(config, n, 42, threads, &actions) == reference,
                "threads = {threads}"
            );
        }
        assert!(vec_rollout(config, n, 43, 2, &actions) != reference);
    }
}

#[test]
fn vec_env_keeps_final_observations_and_reports_finished_episodes() {
    let envs = (0..4)
        .map(|_| Footstep2d::new(Footstep2dConfig::new(false, false)))
        .collect();
    let mut venv = VecEnv::new(envs, 9).unwrap();
    let mut finished = 0;
    for step in 1..=100 {
        venv.step(&[0.0; 24]).unwrap(); // standing still: every episode times out at step 100
        assert_eq!(
            venv.finished_episodes().count(),
            if step == 100 { 4 } else { 0 }
        );
        for (i, info) in venv.finished_episodes() {
            finished += 1;
            assert_eq!((info.length, info.outcome), (100, Outcome::Timeout));
            let fin = venv.final_observation(i).unwrap();
            // The final observation still has the old goal; the current one is a new episode's.
            assert_ne!(fin, &venv.observations()[i * 17..(i + 1) * 17]);
            assert!(
                venv.observations()[i * 17 + 5..(i + 1) * 17]
                    .iter()
                    .all(|&v| v == 0.0)
            );
        }
    }
    assert_eq!(finished, 4);
    assert!(venv.transitions().all(|t| t.truncated && !t.terminated));
    assert!(matches!(
        venv.step(&[0.0; 23]),
        Err(EnvError::ActionLength {
            expected: 24,
            got: 23,
            ..
        })
    ));
}

/// A goal 1.5 m ahead and an obstacle of radius 0.1 m at (x, 0.215): beside the way, 0.115 m
/// from the torso circle's centre on the line ahead.
fn obstacle_beside(x: f64) -> Scenario {
    Scenario {
        obstacles: vec![Circle {
            x,
            y: 0.215,
            radius: 0.1,
        }],
        ..Scenario::open(Pose2::new(1.5, 0.0, 0.0))
    }
}

#[test]
fn with_body_collisions_a_step_that_pushes_the_body_into_an_obstacle_collides() {
    let with_body = |scenario: Scenario| {
        let mut config = Footstep2dConfig::new(true, false);
        config.options.body_collision = true;
        let mut env = Footstep2d::new(config);
        let mut obs = vec![0.0; env.spec().observation.dim()];
        env.reset_to(scenario, 0, &mut obs).unwrap();
        (env, obs)
    };
    let forward = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    // After the step the torso circle passes 0.015 m clear of the obstacle (the thesis' rule),
    // but the standing body reaches 0.145 m to the left and would overlap it by 0.03 m.
    let (mut plain, mut obs) = env_at(obstacle_beside(0.234), true);
    assert_eq!(plain.step(&forward, &mut obs).unwrap().outcome, None);
    let (mut body, mut obs) = with_body(obstacle_beside(0.234));
    let t = body.step(&forward, &mut obs).unwrap();
    assert_eq!(t.outcome, Some(Outcome::Collision));
    assert!(t.terminated);
    // A start whose body already overlaps the obstacle by 0.03 m may step out of it, or only
    // part of the way out (1.5 m × 0.1 × 0.103 m to the right: 0.015 m deep), but not further
    // in (0.007 m to the left: 0.037 m deep, the torso circle still clear).
    let right = [0.0, -0.1, 0.0, 0.0, -0.1, 0.0];
    let left = [0.0, 0.045, 0.0, 0.0, 0.045, 0.0];
    for (step, with, without) in [
        (forward, None, None),
        (right, None, None),
        (left, Some(Outcome::Collision), None),
    ] {
        let (mut body, mut obs) = with_body(obstacle_beside(0.0));
        assert_eq!(
            body.step(&step, &mut obs).unwrap().outcome,
            with,
            "{step:?}"
        );
        let (mut plain, mut obs) = env_at(obstacle_beside(0.0), true);
        assert_eq!(
            plain.step(&step, &mut obs).unwrap().outcome,
            without,
            "{step:?}"
        );
    }
}
