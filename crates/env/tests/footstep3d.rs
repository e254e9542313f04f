//! Episode basics of `Footstep3d`: spaces, observation, determinism, falls, ball contact,
//! reaching a near goal, and saving and restoring its state mid-episode.

use env::footstep::task::{FootstepTask, StepEvents};
use env::footstep::{Circle, Scenario};
use env::{
    DomainRandomisation, Env, Footstep2d, Footstep2dConfig, Footstep3d, Footstep3dConfig, Pushes,
};
use env::{Outcome, ScenarioEnv};
use rand::{RngExt, SeedableRng};
use std::time::Instant;
use walk::Pose2;

fn env(config: Footstep3dConfig) -> (Footstep3d, Vec<f32>) {
    let env = Footstep3d::new(config).unwrap();
    let obs = vec![0.0; env.spec().observation.dim()];
    (env, obs)
}

#[test]
fn spaces_equal_footstep2d_and_the_observation_is_the_tasks() {
    for obstacles in [false, true] {
        let two = Footstep2d::new(Footstep2dConfig::new(obstacles, false));
        let (three, _) = env(Footstep3dConfig::new(obstacles, false));
        assert_eq!(two.spec().observation, three.spec().observation);
        assert_eq!(two.spec().action, three.spec().action);
    }
    let config = Footstep3dConfig::new(true, false);
    let (mut env, mut obs) = env(config);
    let scenario = Scenario {
        goal: Pose2::new(1.0, 0.5, 0.3),
        obstacles: vec![Circle {
            x: 0.5,
            y: 0.6,
            radius: 0.2,
        }],
        ball: Some(Circle {
            x: 1.17,
            y: 0.56,
            radius: 0.07,
        }),
    };
    env.reset_to(scenario.clone(), 3, &mut obs).unwrap();
    let start = env.pose();
    assert!(start.x.abs() < 1e-3 && start.y.abs() < 1e-3 && start.theta.abs() < 1e-3);
    // The same task fed with the simulated poses writes the same observations.
    let goal = scenario.goal;
    let mut task = FootstepTask::new(config.task);
    let mut expect = vec![0.0; obs.len()];
    task.begin(scenario, &start, &mut expect);
    assert_eq!(obs, expect);
    let actions = [
        [0.5, 0.0, 0.1, 0.5, 0.0, 0.1],
        [2.0, -0.3, 0.0, 0.4, 0.2, -0.1],
    ];
    for a in actions {
        let t = env.step(&a.map(|v| v as f32), &mut obs).unwrap();
        let clipped = a.map(|v: f64| f64::from(v as f32).clamp(-1.0, 1.0));
        let te = task.step(&env.pose(), &clipped, StepEvents::default(), &mut expect);
        assert_eq!(obs, expect);
        assert_eq!(t, te);
        // And those poses are the simulated torso's: the goal distance observed is the one
        // from the rapier torso body to the goal.
        let torso = env.robot().world().sensors().base_pose.translation.vector;
        let d = (goal.x - torso.x).hypot(goal.y - torso.y);
        assert!(
            (f64::from(obs[0]) - d.tanh()).abs() < 1e-6,
            "{} vs tanh({d})",
            obs[0]
        );
        assert_eq!(env.last_reward_terms(), task.last_reward_terms());
    }
    // The robot walked forward, and feet() are the simulated soles beside the pose.
    let (p, f) = (env.pose(), env.feet());
    assert!(p.x > 0.05, "{p:?}");
    let mid = Pose2::mean(&f.left, &f.right);
    assert!((mid.x - p.x).hypot(mid.y - p.y) < 0.1, "{mid:?} {p:?}");
    assert!(f.left.to_local(&f.right).y < -0.1, "{f:?}");
}

#[test]
fn same_seed_gives_bitwise_equal_episodes() {
    let run = || {
        let (mut env, mut obs) = env(Footstep3dConfig::new(false, true));
        env.reset(Some(11), &mut obs).unwrap();
        let mut trace = vec![obs.clone()];
        for k in 0..4 {
            let a = [0.3, 0.1 * k as f32, -0.2, 0.6, 0.0, 0.1];
            let t = env.step(&a, &mut obs).unwrap();
            trace.push(obs.clone());
            trace.push(vec![t.reward]);
        }
        (trace, env.feet(), env.pose())
    };
    let (a, b) = (run(), run());
    assert_eq!(a.0, b.0);
    assert_eq!(a.1, b.1);
    assert_eq!(a.2, b.2);
}

#[test]
fn a_robot_too_weak_to_stand_falls_and_the_episode_ends() {
    // Each step's reward and penalty, until the episode ends, with a fall penalty of `penalty`.
    let fall = |penalty: f64| {
        let mut config = Footstep3dConfig::new(false, false);
        config.options.randomisation = DomainRandomisation {
            servo_gain_scale: Some([0.05, 0.05]),
            ..Default::default()
        };
        config.options.fall_penalty = penalty;
        let (mut env, mut obs) = env(config);
        env.reset_to(Scenario::open(Pose2::new(1.0, 0.0, 0.0)), 1, &mut obs)
            .unwrap();
        let mut steps = Vec::new();
        for _ in 0..6 {
            let t = env.step(&[0.0; 6], &mut obs).unwrap();
            steps.push((t.reward, env.last_reward_terms().penalty));
            if t.done() {
                assert_eq!(t.outcome, Some(Outcome::Fall));
                assert!(t.terminated && !t.truncated);
                assert!(env.robot().fallen());
                assert!(env.step(&[0.0; 6], &mut obs).is_err());
                return steps;
            }
        }
        panic!("the weak robot did not fall: {steps:?}");
    };
    // The fall penalty costs reward in the falling step and nowhere else.
    let (plain, penalised) = (fall(0.0), fall(30.0));
    assert_eq!(plain.len(), penalised.len());
    let last = plain.len() - 1;
    for (k, (a, b)) in plain.iter().zip(&penalised).enumerate() {
        let expected = if k == last { 30.0 } else { 0.0 };
        assert_eq!((a.1, b.1), (0.0, expected), "step {k}");
        assert!(
            (a.0 - b.0 - expected as f32).abs() < 1e-4,
            "step {k}: {a:?} {b:?}"
        );
    }
    // A normal robot standing in place does not fall.
    let (mut env, mut obs) = self::env(Footstep3dConfig::new(false, false));
    env.reset_to(Scenario::open(Pose2::new(1.0, 0.0, 0.0)), 1, &mut obs)
        .unwrap();
    for _ in 0..3 {
        assert_eq!(env.step(&[0.0; 6], &mut obs).unwrap().outcome, None);
    }
}

#[test]
fn touching_the_ball_ends_the_episode_only_when_asked() {
    // The ball lies just ahead of the right foot; walking forward kicks it.
    let scenario = Scenario {
        goal: Pose2::new(2.0, 0.0, 0.0),
        obstacles: vec![],
        ball: Some(Circle {
            x: 0.2,
            y: 0.0,
            radius: 0.07,
        }),
    };
    let mut outcomes = Vec::new();
    for terminate in [false, true] {
        let mut config = Footstep3dConfig::new(true, false);
        config.options.terminate_on_ball_contact = terminate;
        let (mut env, mut obs) = env(config);
        env.reset_to(scenario.clone(), 0, &mut obs).unwrap();
        let mut outcome = None;
        let (mut kicked_at, mut steps) = (None, 0);
        for k in 0..6 {
            steps += 1;
            let t = env.step(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0], &mut obs).unwrap();
            outcome = t.outcome;
            let ball = env.robot().world().ball_position().unwrap();
            if kicked_at.is_none() && (ball.x - 0.2).hypot(ball.y) > 0.01 {
                kicked_at = Some(k);
            }
            if t.done() {
                break;
            }
        }
        outcomes.push((outcome, kicked_at, steps));
    }
    // Both robots kick the ball in the same step; only the one asked to stops there.
    let (kept_on, ended) = (outcomes[0], outcomes[1]);
    assert_eq!(ended.0, Some(Outcome::Collision));
    assert!(kept_on.1.is_some() && kept_on.1 == ended.1, "{outcomes:?}");
    assert_ne!(kept_on.0, Some(Outcome::Collision), "{outcomes:?}");
    assert!(
        kept_on.2 > ended.2,
        "the walk goes on after the kick: {outcomes:?}"
    );
}

#[test]
fn a_scripted_walker_reaches_a_near_goal() {
    let (mut env, mut obs) = env(Footstep3dConfig::new(false, false));
    let goal = Pose2::new(0.3, 0.1, 0.2);
    env.reset_to(Scenario::open(goal), 0, &mut obs).unwrap();
    let mut outcome = None;
    for _ in 0..40 {
        // Half the goal's offset in the robot frame per single step, as a fraction of the
        // step limits, and at most half the limits (full forward steps fall, see walking3d.rs).
        let rel = env.pose().to_local(&goal);
        let a = [rel.x / 0.156, rel.y / 0.103, rel.theta / 0.764]
            .map(|v| (0.5 * v).clamp(-0.5, 0.5) as f32);
        let t = env
            .step(&[a[0], a[1], a[2], a[0], a[1], a[2]], &mut obs)
            .unwrap();
        outcome = t.outcome;
        if t.done() {
            break;
        }
    }
    assert_eq!(outcome, Some(Outcome::Success), "ended at {:?}", env.pose());
}

#[test]
fn the_gap_measurement_counts_every_single_step_that_did_not_fall() {
    let r = env::footstep3d::gap::measure(Default::default(), 8, 5).unwrap();
    assert_eq!(r.single_steps, 2 * (8 - r.falls));
    assert!(r.single_steps > 0);
    let p = r.footstep2d.position;
    // Consistent statistics (the gap's bounds are checked in footstep_gap.rs).
    assert!(p.max_abs >= p.mean && p.std >= 0.0, "{p:?}");
}

/// Random pushes: off, the walk on the spot is unchanged; certain and strong, the robot falls;
/// the same seed gives the same pushes.
#[test]
fn random_pushes_are_seeded_and_strong_ones_make_the_robot_fall() {
    let run = |pushes: Option<Pushes>| {
        let mut config = Footstep3dConfig::new(false, false);
        config.options.randomisation.pushes = pushes;
        let (mut env, mut obs) = env(config);
        env.reset_to(Scenario::open(Pose2::new(1.0, 0.0, 0.0)), 4, &mut obs)
            .unwrap();
        let mut outcome = None;
        for _ in 0..4 {
            let t = env.step(&[0.0; 6], &mut obs).unwrap();
            outcome = t.outcome;
            if t.done() {
                break;
            }
        }
        (outcome, env.pose())
    };
    let calm = run(None);
    assert_eq!(calm.0, None);
    let never = run(Some(Pushes {
        probability: 0.0,
        impulse_ns: [5.0, 5.0],
        duration_s: 0.0,
    }));
    assert_eq!(never, calm);
    let hard = Some(Pushes {
        probability: 1.0,
        impulse_ns: [8.0, 10.0],
        duration_s: 0.0,
    });
    let shoved = run(hard);
    assert_eq!(shoved.0, Some(Outcome::Fall));
    assert_eq!(run(hard), shoved);
    let bad = DomainRandomisation {
        pushes: Some(Pushes {
            probability: 1.5,
            impulse_ns: [1.0, 2.0],
            duration_s: 0.0,
        }),
        ..Default::default()
    };
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("pushes.probability") && e.contains("1.5"), "{e}");
}

/// Obstacles (and so a ball), noise, randomised friction, mass and servos and random pushes,
/// with short episodes: the task's and the randomisation's generators both matter after a
/// restore.
fn resumable_config() -> Footstep3dConfig {
    let mut config = Footstep3dConfig::new(true, true);
    config.task.max_steps = 4;
    config.options.randomisation = DomainRandomisation {
        friction: Some([0.4, 0.6]),
        extra_mass_kg: Some([0.0, 1.0]),
        servo_gain_scale: Some([0.8, 1.2]),
        pushes: Some(Pushes {
            probability: 0.5,
            impulse_ns: [0.5, 1.5],
            duration_s: 0.0,
        }),
    };
    config
}

/// Steps with `actions`, resetting (from the environment's own stream) when an episode ends;
/// returns every observation, transition and pose.
fn play(env: &mut Footstep3d, obs: &mut [f32], actions: &[[f32; 6]]) -> Vec<String> {
    let mut trace = Vec::new();
    for a in actions {
        let t = env.step(a, obs).unwrap();
        trace.push(format!("{obs:?} {t:?} {:?} {:?}", env.pose(), env.feet()));
        if t.done() {
            env.reset(None, obs).unwrap();
            trace.push(format!("reset {obs:?} {:?}", env.pose()));
        }
    }
    trace
}

#[test]
fn a_restored_environment_continues_bit_for_bit() {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
    let actions: Vec<[f32; 6]> = (0..16)
        .map(|_| std::array::from_fn(|_| rng.random_range(-1.0f32..1.0)))
        .collect();
    let (mut env, mut obs) = env(resumable_config());
    env.reset(Some(21), &mut obs).unwrap();
    // Ends mid-episode (4-step episodes), after one reset.
    play(&mut env, &mut obs, &actions[..6]);

    let start = Instant::now();
    let state = env.save_state().expect("Footstep3d saves its state");
    let text = serde_json::to_string(&state).unwrap();
    let saved = start.elapsed();
    let start = Instant::now();
    let (mut copy, mut copy_obs) = self::env(resumable_config());
    let built = start.elapsed();
    // The episode's randomised simulation settings differ from a new environment's: this
    // load rebuilds the robot model.
    copy.load_state(serde_json::from_str(&text).unwrap())
        .unwrap();
    let loaded = start.elapsed();
    // Now the settings agree: loading again reuses the model.
    let start = Instant::now();
    copy.load_state(serde_json::from_str(&text).unwrap())
        .unwrap();
    let reloaded = start.elapsed();
    eprintln!(
        "Footstep3d state: {} bytes of JSON; save {saved:?}, load {loaded:?} (of which \
         Footstep3d::new {built:?}), load reusing the model {reloaded:?}",
        text.len()
    );
    copy_obs.copy_from_slice(&obs);
    assert_eq!(copy.pose(), env.pose());
    assert_eq!(copy.feet(), env.feet());

    let straight = play(&mut env, &mut obs, &actions[6..]);
    let resumed = play(&mut copy, &mut copy_obs, &actions[6..]);
    assert!(straight.iter().filter(|l| l.starts_with("reset")).count() >= 2);
    assert_eq!(resumed, straight);
}

#[test]
fn a_state_of_other_options_is_refused_with_the_options_named() {
    let (mut env, mut obs) = env(resumable_config());
    env.reset(Some(2), &mut obs).unwrap();
    env.step(&[0.3; 6], &mut obs).unwrap();
    let state = env.save_state().unwrap();

    let mut other_config = resumable_config();
    other_config.task.noise = false;
    other_config.options.terminate_on_ball_contact = true;
    let (mut other, mut other_obs) = self::env(other_config);
    other.reset(Some(2), &mut other_obs).unwrap();
    let before = (other.pose(), other.feet());
    let e = other.load_state(state.clone()).unwrap_err().to_string();
    assert!(
        e.contains("footstep3d")
            && e.contains("task.noise: saved true, this false")
            && e.contains("options.terminate_on_ball_contact: saved false, this true")
            && !e.contains("obstacles"),
        "{e}"
    );
    assert_eq!(
        (other.pose(), other.feet()),
        before,
        "unchanged after a refusal"
    );

    // A 2D state is no 3D state.
    let flat = Footstep2d::new(Footstep2dConfig::new(true, true));
    let e = env
        .load_state(flat.save_state().unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("cannot restore the footstep3d state"), "{e}");
}

/// The standing robot's collision boxes, projected on the ground round its navigation pose,
/// span `STANDING_FOOTPRINT`: wider than the thesis' robot radius (0.1 m), which the scenario
/// generator keeps obstacles outside.
#[test]
fn the_standing_robot_is_wider_than_the_thesis_robot_radius() {
    let (mut e, mut obs) = env(Footstep3dConfig::new(true, false));
    e.reset_to(Scenario::open(Pose2::new(1.0, 0.0, 0.0)), 0, &mut obs)
        .unwrap();
    let (mut x, mut y) = (
        (f64::INFINITY, f64::NEG_INFINITY),
        (f64::INFINITY, f64::NEG_INFINITY),
    );
    for b in e.robot().world().link_boxes() {
        let h = b.half_extents;
        for corner in 0..8 {
            let sign = |bit: u32| if corner & (1 << bit) == 0 { -1.0 } else { 1.0 };
            let p = b.pose * nalgebra::Point3::new(sign(0) * h.x, sign(1) * h.y, sign(2) * h.z);
            (x, y) = ((x.0.min(p.x), x.1.max(p.x)), (y.0.min(p.y), y.1.max(p.y)));
        }
    }
    let near = |a: f64, b: f64| (a - b).abs() < 0.005;
    let f = env::footstep3d::STANDING_FOOTPRINT;
    assert!(near(x.0, -f.back) && near(x.1, f.front), "x {x:?}");
    assert!(near(y.0, -f.right) && near(y.1, f.left), "y {y:?}");
    assert!(y.1.min(-y.0) > env::footstep::scenario::ROBOT_RADIUS + 0.04);
}

/// Full speed ahead in every episode.
struct Forward;

impl env::evaluation::Controller for Forward {
    fn act(&mut self, _: &[env::evaluation::Percept<'_>], actions: &mut [f32]) {
        for a in actions.chunks_exact_mut(6) {
            a.copy_from_slice(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        }
    }
}

#[test]
fn an_evaluation_records_the_first_step_that_touched_an_obstacle() {
    let mut config = Footstep3dConfig::new(true, false);
    config.task.max_steps = 6;
    let with = |obstacles: Vec<Circle>, ball: Option<Circle>| Scenario {
        goal: Pose2::new(3.0, 0.0, 0.0),
        obstacles,
        ball,
    };
    let post = |x: f64, y: f64| Circle { x, y, radius: 0.1 };
    let scenarios = [
        // A post in the way, its surface 0.3 m ahead of the torso.
        with(vec![post(0.4, 0.0)], None),
        // Posts well off the path, and a ball kicked on the way: no obstacle touched.
        with(
            vec![post(0.5, 1.0), post(0.5, -1.0)],
            Some(Circle {
                x: 0.2,
                y: 0.0,
                radius: 0.07,
            }),
        ),
    ];
    let mut envs: Vec<Footstep3d> = (0..2).map(|_| Footstep3d::new(config).unwrap()).collect();
    let results = env::evaluation::run_scenarios(&mut envs, &scenarios, 0, &mut Forward).unwrap();
    let touch = results[0].first_touch;
    assert!(
        touch.is_some_and(|s| (1..=results[0].steps).contains(&s)),
        "{:?}",
        results[0]
    );
    assert_eq!(results[1].first_touch, None, "{:?}", results[1]);
    // The ball was kicked: it left where it lay.
    let ball = envs[1].robot().world().ball_position().unwrap();
    assert!((ball.x - 0.2).hypot(ball.y) > 0.01, "ball at {ball:?}");
}

#[test]
fn the_contact_penalty_costs_reward_only_in_steps_that_push_on_an_obstacle() {
    // A post in the way, its surface 0.3 m ahead of the torso: walking on pushes on it.
    let scenario = Scenario {
        goal: Pose2::new(3.0, 0.0, 0.0),
        obstacles: vec![Circle {
            x: 0.4,
            y: 0.0,
            radius: 0.1,
        }],
        ball: None,
    };
    let walk = |penalty: f64| {
        let mut config = Footstep3dConfig::new(true, false);
        config.options.contact_penalty = penalty;
        let (mut env, mut obs) = env(config);
        env.reset_to(scenario.clone(), 0, &mut obs).unwrap();
        let mut steps = Vec::new();
        for _ in 0..6 {
            let t = env.step(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0], &mut obs).unwrap();
            let terms = *env.last_reward_terms();
            steps.push((t.reward, terms.penalty, env.touched_obstacle(), obs.clone()));
            if t.done() {
                break;
            }
        }
        steps
    };
    let (plain, penalised) = (walk(0.0), walk(2.0));
    assert_eq!(plain.len(), penalised.len());
    let mut touching = 0;
    for (k, (a, b)) in plain.iter().zip(&penalised).enumerate() {
        // The penalty changes the reward only: the walk and what the policy sees are the same.
        assert_eq!(a.3, b.3, "step {k}");
        assert_eq!((a.1, a.2), (0.0, b.2), "step {k}");
        // It is the weight times the fraction of the step spent pushing: (0, 2] when touching.
        assert_eq!(b.1 > 0.0, b.2, "step {k}: {b:?}");
        assert!(b.1 <= 2.0, "step {k}: {b:?}");
        assert!(
            (a.0 - b.0 - b.1 as f32).abs() < 1e-5,
            "step {k}: {a:?} {b:?}"
        );
        touching += usize::from(b.2);
    }
    assert!(touching > 0, "the walk never pushed on the post");
}
