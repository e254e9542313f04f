//! [`BaselineController`]: the navigation baseline behind the [`Controller`] interface the
//! learned policy also implements, so that `cli eval` runs either on any scenario set.
//!
//! Per episode (keyed by the percept's episode index, started afresh when its step count is 0)
//! it builds the costmaps once (the obstacles do not move), then every environment step:
//! chooses the target of the approach strategy (§4.4), replans the global path from the pose
//! estimate, asks the carrot planner for a velocity (§4.3) and turns the velocity into the two
//! single steps with the walking engine's velocity rule (spec §7): the left foot's step, then the
//! right foot's, each normalised by the step limits to the action in [−1, 1]. Episodes are
//! planned in parallel; each depends only on its own percepts, so results are deterministic.

use crate::local::CarrotPlanner;
use crate::params::BaselineParams;
use env::Scenario;
use env::evaluation::{Controller, Percept};
use env::footstep::task::ACTION_DIM;
use nav::Costmap;
use nav::{Path, Planner, densify};
use rayon::prelude::*;
use std::cell::RefCell;
use walk::{Foot, Pose2, Velocity, WalkParams, footstep_from_velocity, wrap_angle};

/// The stage of the approach strategy (thesis §4.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Heading for the pose behind the goal.
    Behind,
    /// Heading for the goal itself.
    Final,
}

/// The last plan of one episode, for drawing (`cli render`).
#[derive(Clone, Debug, PartialEq)]
pub struct LastPlan {
    /// The approach stage the plan was made in.
    pub phase: Phase,
    /// The pose estimate it planned from.
    pub pose: Pose2,
    /// The target: the pose behind the goal, or the goal.
    pub target: Pose2,
    /// The global path's vertices (world frame), from the robot to the target; a straight line
    /// if the planner found no path (see `planned`).
    pub path: Path,
    /// Whether the global planner found the path (else it is the straight fallback).
    pub planned: bool,
    /// The local planner's carrot.
    pub carrot: (f64, f64),
    /// The velocity command.
    pub velocity: Velocity,
}

/// A read-only view of an episode's last planning cycle.
#[derive(Clone, Copy, Debug)]
pub struct PlanView<'a> {
    /// The costmap the plan was made on (without the ball in the final approach if
    /// `approach.ignore_ball_on_final`).
    pub costmap: &'a Costmap,
    /// The plan.
    pub plan: &'a LastPlan,
}

/// One episode's state.
#[derive(Clone, Debug)]
struct Episode {
    with_ball: Costmap,
    without_ball: Option<Costmap>,
    phase: Phase,
    local: CarrotPlanner,
    last: Option<LastPlan>,
}

impl Episode {
    fn new(params: &BaselineParams, scenario: &Scenario) -> Self {
        let start = Scenario::START;
        let centre = (
            0.5 * (start.x + scenario.goal.x),
            0.5 * (start.y + scenario.goal.y),
        );
        let with_ball = Costmap::build(&params.costmap, centre, scenario.circles());
        let without_ball = (params.approach.ignore_ball_on_final && scenario.ball.is_some())
            .then(|| Costmap::build(&params.costmap, centre, &scenario.obstacles));
        Episode {
            with_ball,
            without_ball,
            phase: if params.approach.distance > 0.0 {
                Phase::Behind
            } else {
                Phase::Final
            },
            local: CarrotPlanner::new(params.local),
            last: None,
        }
    }

    fn costmap(&self) -> &Costmap {
        match (self.phase, &self.without_ball) {
            (Phase::Final, Some(map)) => map,
            _ => &self.with_ball,
        }
    }

    /// One planning cycle from the pose estimate: the velocity command.
    fn cycle(
        &mut self,
        params: &BaselineParams,
        planner: &mut Planner,
        pose: &Pose2,
        goal: &Pose2,
    ) -> Velocity {
        let behind = goal.compose(&Pose2::new(-params.approach.distance, 0.0, 0.0));
        if self.phase == Phase::Behind
            && pose.distance(&behind) < params.approach.switch_distance
            && wrap_angle(behind.theta - pose.theta).abs() < params.approach.switch_angle
        {
            self.phase = Phase::Final;
        }
        let target = match self.phase {
            Phase::Behind => behind,
            Phase::Final => *goal,
        };
        let map = self.costmap();
        let from = (pose.x, pose.y);
        let to = (target.x, target.y);
        let (path, planned) = match planner.plan(map, &params.planner, from, to) {
            Some(path) => (path, true),
            None => (vec![from, to], false),
        };
        // §6.2.2: inside an inflated obstacle the plan begins with the way out.
        let inside = !map.cell_of(pose.x, pose.y).is_some_and(|c| map.is_free(c));
        let command = if planned && inside && params.local.escape_speed > 0.0 && path.len() > 2 {
            self.local.escape(pose, path[1])
        } else {
            let dense = densify(&path, map.resolution());
            self.local.command(pose, &dense, &target)
        };
        self.last = Some(LastPlan {
            phase: self.phase,
            pose: *pose,
            target,
            path,
            planned,
            carrot: command.carrot,
            velocity: command.velocity,
        });
        command.velocity
    }
}

/// The action of one environment step walking at `velocity`: the left foot's single step,
/// then the right foot's, from the walking engine's velocity rule, each component divided by
/// its step limit (the inverse of `FootstepGeometry::scale`).
pub fn velocity_to_action(walk: &WalkParams, velocity: &Velocity) -> [f32; ACTION_DIM] {
    let limits = walk.step_limits;
    let mut action = [0.0f32; ACTION_DIM];
    for (k, foot) in [Foot::Left, Foot::Right].into_iter().enumerate() {
        let step = footstep_from_velocity(walk, velocity, foot);
        action[3 * k] = (step.x / limits.x).clamp(-1.0, 1.0) as f32;
        action[3 * k + 1] = (step.y / limits.y).clamp(-1.0, 1.0) as f32;
        action[3 * k + 2] = (step.theta / limits.theta).clamp(-1.0, 1.0) as f32;
    }
    action
}

thread_local! {
    /// Each worker thread's search buffers, reused across episodes and steps.
    static PLANNER: RefCell<Planner> = RefCell::new(Planner::new());
}

/// The navigation baseline as a [`Controller`] of footstep environments.
pub struct BaselineController {
    params: BaselineParams,
    walk: WalkParams,
    episodes: Vec<Option<Episode>>,
}

impl BaselineController {
    /// A controller with `params` that commands a walking engine with `walk`'s velocity rule
    /// and step limits (which must be the environment's footstep limits).
    pub fn new(params: BaselineParams, walk: WalkParams) -> Self {
        BaselineController {
            params,
            walk,
            episodes: Vec::new(),
        }
    }

    /// The baseline with `params` as an approach of an evaluation suite, named `label`: it runs
    /// every set in `envs`, a fresh controller for each environment's walking.
    pub fn approach(
        params: BaselineParams,
        label: String,
        envs: Vec<env::EnvName>,
    ) -> env::evaluation::suite::Approach {
        env::evaluation::suite::Approach {
            label,
            description: "the navigation baseline (thesis §4): costmap, Theta*, carrot planner"
                .into(),
            controller: Box::new(move |env| {
                Box::new(BaselineController::new(params, env.walk_params()))
            }),
            obstacles: None,
            route: None,
            imu: false,
            shield: None,
            envs,
            baseline: true,
            run_dir: None,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &BaselineParams {
        &self.params
    }

    /// The last planning cycle of `episode`, if it has had one.
    pub fn last_plan(&self, episode: usize) -> Option<PlanView<'_>> {
        let e = self.episodes.get(episode)?.as_ref()?;
        Some(PlanView {
            costmap: e.costmap(),
            plan: e.last.as_ref()?,
        })
    }
}

impl Controller for BaselineController {
    /// Plans each percept's episode; a percept without the task state (not a footstep
    /// environment) gets the zero action: standing still.
    fn act(&mut self, percepts: &[Percept<'_>], actions: &mut [f32]) {
        if let Some(max) = percepts.iter().map(|p| p.episode).max()
            && self.episodes.len() <= max
        {
            self.episodes.resize(max + 1, None);
        }
        // Move each active episode's state out, so the batch can be planned in parallel.
        let mut states: Vec<Option<Episode>> = percepts
            .iter()
            .map(|p| self.episodes[p.episode].take())
            .collect();
        let (params, walk) = (&self.params, &self.walk);
        percepts
            .par_iter()
            .zip(states.par_iter_mut())
            .zip(actions.par_chunks_mut(ACTION_DIM))
            .for_each(|((percept, state), action)| {
                let Some(task) = &percept.task else {
                    action.fill(0.0);
                    return;
                };
                if task.steps == 0 || state.is_none() {
                    *state = Some(Episode::new(params, task.scenario));
                }
                let episode = state.as_mut().expect("just set");
                let velocity = PLANNER.with_borrow_mut(|planner| {
                    episode.cycle(params, planner, &task.pose_estimate, &task.scenario.goal)
                });
                action.copy_from_slice(&velocity_to_action(walk, &velocity));
            });
        for (percept, state) in percepts.iter().zip(states) {
            self.episodes[percept.episode] = state;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use env::evaluation::{Summary, run_scenarios};
    use env::footstep::Circle;
    use env::{Footstep2d, Footstep2dConfig, Outcome};
    use walk::{Feet, FootstepGeometry};

    #[test]
    fn the_action_walks_at_the_commanded_velocity_in_the_footstep_model() {
        let walk = WalkParams::default();
        let geometry = FootstepGeometry::default();
        assert_eq!(geometry.limits, walk.step_limits);
        let v = Velocity::new(0.2, 0.06, 0.3);
        let action = velocity_to_action(&walk, &v);
        // Each single step scales back to the velocity rule's footstep.
        for (k, foot) in [Foot::Left, Foot::Right].into_iter().enumerate() {
            let a = [action[3 * k], action[3 * k + 1], action[3 * k + 2]].map(f64::from);
            let step = geometry.scale(a);
            let expected = footstep_from_velocity(&walk, &v, foot);
            assert!((step.x - expected.x).abs() < 1e-6);
            assert!((step.y - expected.y).abs() < 1e-6);
            assert!((step.theta - expected.theta).abs() < 1e-6);
        }
        // Walking straight, the robot advances 2 · vx · T/2 · multiplier per double step once
        // the feet leapfrog.
        let forward = velocity_to_action(&walk, &Velocity::new(0.2, 0.0, 0.0)).map(f64::from);
        let feet = geometry.double_step(&Feet::standing(geometry.foot_distance), &forward);
        let again = geometry.double_step(&feet, &forward);
        let advance = again.navigation_pose().x - feet.navigation_pose().x;
        let expected = 2.0 * 0.2 * walk.half_period() * walk.x_speed_multiplier;
        assert!((advance - expected).abs() < 1e-6, "{advance} vs {expected}");
        // Too fast: clamped to the unit box.
        let fast = velocity_to_action(&walk, &Velocity::new(9.0, -9.0, 9.0));
        assert_eq!(fast, [1.0, 0.0, 1.0, 1.0, -1.0, 1.0]);
    }

    fn run(scenarios: &[Scenario], params: BaselineParams, noise: bool) -> Vec<Outcome> {
        let obstacles = scenarios.iter().any(|s| s.ball.is_some());
        let mut config = Footstep2dConfig::new(obstacles, noise);
        config.task.max_steps = env::footstep::task::EVALUATION_MAX_STEPS;
        let mut envs: Vec<Footstep2d> = scenarios.iter().map(|_| Footstep2d::new(config)).collect();
        let mut controller = BaselineController::new(params, WalkParams::default());
        let results = run_scenarios(&mut envs, scenarios, 3, &mut controller).unwrap();
        let summary = Summary::new(&results);
        assert_eq!(summary.episodes, scenarios.len());
        results.iter().map(|r| r.outcome).collect()
    }

    #[test]
    fn reaches_goals_in_footstep2d_without_obstacles() {
        let goals = [
            Pose2::new(1.0, 0.0, 0.0),
            Pose2::new(-0.8, 0.6, 2.5),
            Pose2::new(0.3, -1.2, -1.0),
            Pose2::new(0.0, 0.4, 0.0),
        ];
        let scenarios: Vec<Scenario> = goals.iter().map(|g| Scenario::open(*g)).collect();
        for params in [BaselineParams::tuned(), BaselineParams::reference()] {
            let outcomes = run(&scenarios, params, false);
            assert!(
                outcomes.iter().all(|o| *o == Outcome::Success),
                "{outcomes:?}"
            );
        }
    }

    #[test]
    fn walks_round_an_obstacle_on_the_way_and_keeps_the_last_plan() {
        let goal = Pose2::new(2.0, 0.0, 0.0);
        let scenario = Scenario {
            obstacles: vec![Circle {
                x: 1.0,
                y: 0.05,
                radius: 0.3,
            }],
            ball: Some(Scenario::ball_for(&goal)),
            goal,
        };
        scenario.check().unwrap();
        // Walking straight would hit the obstacle.
        let outcomes = run(
            std::slice::from_ref(&scenario),
            BaselineParams::tuned(),
            false,
        );
        assert_eq!(outcomes, [Outcome::Success]);
        // The plan at the start bends round the obstacle and is kept for rendering.
        let mut controller =
            BaselineController::new(BaselineParams::tuned(), WalkParams::default());
        let config = Footstep2dConfig::new(true, false);
        let mut env = Footstep2d::new(config);
        let mut obs = vec![0.0; 53];
        env::ScenarioEnv::reset_to(&mut env, scenario.clone(), 0, &mut obs).unwrap();
        let task = env::evaluation::TaskState {
            pose_estimate: Pose2::IDENTITY,
            scenario: &scenario,
            steps: 0,
        };
        let percept = Percept {
            episode: 0,
            observation: &obs,
            task: Some(task),
        };
        let mut action = [0.0f32; 6];
        controller.act(&[percept], &mut action);
        let view = controller.last_plan(0).unwrap();
        assert!(
            view.plan.planned && view.plan.path.len() > 2,
            "{:?}",
            view.plan.path
        );
        assert_eq!(view.plan.phase, Phase::Behind);
        for p in densify(&view.plan.path, 0.01) {
            assert!(scenario.obstacles[0].surface_distance(p.0, p.1) > 0.1);
        }
        assert!(controller.last_plan(1).is_none());
    }

    #[test]
    fn inside_an_inflated_obstacle_it_first_walks_out_without_turning() {
        // An obstacle just behind-left of the start, 0.11 from it: inside the inflation.
        let obstacle = Circle {
            x: -0.2,
            y: 0.2,
            radius: 0.17,
        };
        let goal = Pose2::new(-1.5, 1.0, 2.0);
        let scenario = Scenario {
            obstacles: vec![obstacle],
            ball: Some(Scenario::ball_for(&goal)),
            goal,
        };
        scenario.check().unwrap();
        let mut controller =
            BaselineController::new(BaselineParams::tuned(), WalkParams::default());
        let obs = vec![0.0f32; 53];
        let percept = Percept {
            episode: 0,
            observation: &obs,
            task: Some(env::evaluation::TaskState {
                pose_estimate: Pose2::IDENTITY,
                scenario: &scenario,
                steps: 0,
            }),
        };
        let mut action = [0.0f32; 6];
        controller.act(&[percept], &mut action);
        let plan = controller.last_plan(0).unwrap().plan;
        assert_eq!(plan.velocity.yaw, 0.0, "{plan:?}");
        assert_eq!((action[2], action[5]), (0.0, 0.0));
        // It walks away from the obstacle: the velocity points away from its centre.
        let v = plan.velocity;
        assert!(v.x * obstacle.x + v.y * obstacle.y < 0.0, "{v:?}");
        // The robot in the footstep model ends farther from the obstacle.
        let g = FootstepGeometry::default();
        let feet = g.double_step(&Feet::standing(g.foot_distance), &action.map(f64::from));
        let p = feet.navigation_pose();
        assert!(obstacle.surface_distance(p.x, p.y) > obstacle.surface_distance(0.0, 0.0));
    }
}
