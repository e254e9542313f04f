//! The route observation: the next points of a global plan around the obstacles, in the robot
//! frame (an extension of spec §3; the thesis' future work §9 asks for obstacle avoidance
//! beyond what the rays alone gave).
//!
//! This is the classic split of a global planner and a local controller, with the learned policy
//! as the local controller: the environment plans a path from the robot to the goal on the
//! baseline's tuned costmap with its Theta* planner (the `nav` crate), keeps it as a
//! [`Route`], and shows the policy the points `spacing`, 2·`spacing`, … metres further along it
//! than the robot's nearest point. The plan is made at the start of an episode and again
//! whenever the robot is more than `replan_distance` from it; without a plan (no path on the
//! map) the route is the straight line to the goal. With localization noise the robot plans and
//! follows the route from its noisy pose estimate, as a robot's own planner would.

use super::scenario::Scenario;
use crate::api::EnvError;
use nav::{Costmap, CostmapParams, Planner, PlannerParams, Route};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use walk::Pose2;

/// The most route points an observation may have.
pub const MAX_WAYPOINTS: u32 = 16;

/// Options of the route observation (`[env.route]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RouteOptions {
    /// Points of the route in the observation, each as tanh(x), tanh(y) in the robot frame.
    pub waypoints: u32,
    /// Arc length between consecutive points, and from the robot's nearest point to the
    /// first [m].
    pub spacing: f64,
    /// The robot replans when it is farther than this from the route [m].
    pub replan_distance: f64,
    /// Where the costmap has no path (its 0.134 m robot radius closes gaps a 0.1 m robot
    /// passes), plan again with this robot radius [m] before taking the straight line to
    /// the goal; none by default.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub no_path_radius: Option<f64>,
}

impl Default for RouteOptions {
    /// Four points 0.25 m apart (a metre ahead, two to four double steps), replanning 0.2 m
    /// off the route.
    fn default() -> Self {
        RouteOptions {
            waypoints: 4,
            spacing: 0.25,
            replan_distance: 0.2,
            no_path_radius: None,
        }
    }
}

impl RouteOptions {
    /// Checks the ranges; the error names the key, its value and what is allowed.
    pub fn validate(&self) -> Result<(), EnvError> {
        let bad = |key: &str, value: String, allowed: &str| {
            Err(EnvError::Config(format!(
                "env.route.{key} = {value}: must be {allowed}"
            )))
        };
        if !(1..=MAX_WAYPOINTS).contains(&self.waypoints) {
            return bad(
                "waypoints",
                self.waypoints.to_string(),
                &format!("in 1..={MAX_WAYPOINTS}"),
            );
        }
        if !(self.spacing > 0.0 && self.spacing <= 2.0) {
            return bad("spacing", self.spacing.to_string(), "in (0, 2] m");
        }
        if !(self.replan_distance > 0.0 && self.replan_distance <= 5.0) {
            return bad(
                "replan_distance",
                self.replan_distance.to_string(),
                "in (0, 5] m",
            );
        }
        if let Some(radius) = self.no_path_radius
            && !(radius > 0.0 && radius <= COSTMAP.robot_radius)
        {
            return bad(
                "no_path_radius",
                radius.to_string(),
                &format!("in (0, {}] m", COSTMAP.robot_radius),
            );
        }
        Ok(())
    }

    /// The options in words: `observing 4 route points 0.25 m apart` (`, planned for a 0.1 m
    /// robot where there is no path` with `no_path_radius`).
    pub fn describe(&self) -> String {
        let narrow = self.no_path_radius.map_or(String::new(), |r| {
            format!(", planned for a {r} m robot where there is no path")
        });
        format!(
            "observing {} route points {} m apart{narrow}",
            self.waypoints, self.spacing
        )
    }

    /// Number of observation values: two per point.
    pub fn observation_dim(&self) -> usize {
        2 * self.waypoints as usize
    }

    /// What each observation value is.
    pub fn labels(&self) -> Vec<String> {
        (1..=self.waypoints)
            .flat_map(|k| {
                let s = f64::from(k) * self.spacing;
                [
                    format!("tanh(route x at +{s:.2} m)"),
                    format!("tanh(route y at +{s:.2} m)"),
                ]
            })
            .collect()
    }
}

/// The costmap the route is planned on: the tuned baseline's.
const COSTMAP: CostmapParams = CostmapParams::TUNED;
/// The planner the route is planned with: the tuned baseline's.
const PLANNER: PlannerParams = PlannerParams::TUNED;

thread_local! {
    /// Each thread's planner buffers: scratch space, so results do not depend on it.
    static PLANNER_BUFFERS: RefCell<Planner> = RefCell::new(Planner::new());
}

/// The route from `from` to the goal of `scenario`: the Theta* path on a map centred between
/// them; if there is none, the path on a map for a robot of `no_path_radius`; else the
/// straight line.
pub fn plan(scenario: &Scenario, from: &Pose2, no_path_radius: Option<f64>) -> Route {
    let (start, goal) = ((from.x, from.y), (scenario.goal.x, scenario.goal.y));
    let centre = (0.5 * (start.0 + goal.0), 0.5 * (start.1 + goal.1));
    let on = |costmap: &CostmapParams| {
        let map = Costmap::build(costmap, centre, scenario.circles());
        PLANNER_BUFFERS.with(|planner| planner.borrow_mut().plan(&map, &PLANNER, start, goal))
    };
    let path = on(&COSTMAP)
        .or_else(|| {
            no_path_radius.and_then(|robot_radius| {
                on(&CostmapParams {
                    robot_radius,
                    ..COSTMAP
                })
            })
        })
        .unwrap_or_else(|| vec![start, goal]);
    Route::new(path)
}

/// Keeps `route` current for the robot at `pose` (planning it if there is none or the robot is
/// too far off it) and writes the points ahead of the robot into `out`, in the robot frame.
pub fn observe(
    options: &RouteOptions,
    scenario: &Scenario,
    route: &mut Option<Route>,
    pose: &Pose2,
    out: &mut [f32],
) {
    let here = (pose.x, pose.y);
    let mut progress = route.as_ref().map(|r| r.project(here));
    if progress.is_none_or(|(_, off)| off > options.replan_distance) {
        let fresh = plan(scenario, pose, options.no_path_radius);
        progress = Some(fresh.project(here));
        *route = Some(fresh);
    }
    let (route, (s, _)) = (route.as_ref().expect("planned"), progress.expect("planned"));
    let (sin, cos) = pose.theta.sin_cos();
    for (k, pair) in out.chunks_exact_mut(2).enumerate() {
        let p = route.point_at(s + (k + 1) as f64 * options.spacing);
        let (dx, dy) = (p.0 - pose.x, p.1 - pose.y);
        pair[0] = (dx * cos + dy * sin).tanh() as f32;
        pair[1] = (dy * cos - dx * sin).tanh() as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nav::Circle;

    fn blocked() -> Scenario {
        Scenario {
            obstacles: vec![Circle {
                x: 1.0,
                y: 0.0,
                radius: 0.3,
            }],
            ..Scenario::open(Pose2::new(2.0, 0.0, 0.0))
        }
    }

    #[test]
    fn the_route_goes_round_an_obstacle_and_ends_at_the_goal() {
        let scenario = blocked();
        let route = plan(&scenario, &Scenario::START, None);
        assert_eq!(route.points()[0], (0.0, 0.0));
        assert_eq!(*route.points().last().unwrap(), (2.0, 0.0));
        assert!(route.length() > 2.1, "{}", route.length());
        let clearance = (0..=100)
            .map(|i| route.point_at(route.length() * f64::from(i) / 100.0))
            .map(|p| scenario.obstacles[0].surface_distance(p.0, p.1))
            .fold(f64::INFINITY, f64::min);
        assert!(clearance >= COSTMAP.robot_radius - 0.05, "{clearance}");
    }

    #[test]
    fn points_ahead_are_in_the_robot_frame_and_replanned_off_the_route() {
        let options = RouteOptions::default();
        let open = Scenario::open(Pose2::new(3.0, 0.0, 0.0));
        let mut route = None;
        let mut out = vec![0.0; options.observation_dim()];
        // Facing +y at the origin: the route along +x is on the robot's right (−y).
        let pose = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        observe(&options, &open, &mut route, &pose, &mut out);
        for (k, pair) in out.chunks_exact(2).enumerate() {
            let ahead = (k + 1) as f64 * options.spacing;
            assert!(pair[0].abs() < 1e-6, "{pair:?}");
            assert!((f64::from(pair[1]) + ahead.tanh()).abs() < 1e-6, "{pair:?}");
        }
        // 0.1 m off the route it is kept; 0.5 m off, it is planned anew from there.
        let planned = route.clone();
        observe(
            &options,
            &open,
            &mut route,
            &Pose2::new(1.0, 0.1, 0.0),
            &mut out,
        );
        assert_eq!(route, planned);
        observe(
            &options,
            &open,
            &mut route,
            &Pose2::new(1.0, 0.5, 0.0),
            &mut out,
        );
        assert_ne!(route, planned);
        assert_eq!(route.as_ref().unwrap().points()[0], (1.0, 0.5));
    }

    #[test]
    fn without_a_path_the_route_is_the_straight_line() {
        // The goal walled in by a ring of obstacles.
        let goal = Pose2::new(2.0, 0.0, 0.0);
        let ring = (0..12)
            .map(|i| {
                let a = f64::from(i) * std::f64::consts::PI / 6.0;
                Circle {
                    x: 2.0 + 0.8 * a.cos(),
                    y: 0.8 * a.sin(),
                    radius: 0.3,
                }
            })
            .collect();
        let scenario = Scenario {
            obstacles: ring,
            ..Scenario::open(goal)
        };
        let route = plan(&scenario, &Scenario::START, None);
        assert_eq!(route.points(), &[(0.0, 0.0), (2.0, 0.0)]);
    }

    #[test]
    fn where_the_costmap_closes_a_gap_the_no_path_radius_plans_through_it() {
        // A wall across the map, of obstacles 0.26 m apart: closed for the costmap's 0.134 m
        // robot, open for a 0.1 m one.
        let wall = (-6..=6)
            .map(|k| Circle {
                x: 1.0,
                y: f64::from(k) * 0.86,
                radius: 0.3,
            })
            .collect();
        let scenario = Scenario {
            obstacles: wall,
            ..Scenario::open(Pose2::new(2.0, 0.0, 0.0))
        };
        let straight = plan(&scenario, &Scenario::START, None);
        assert_eq!(straight.points(), &[(0.0, 0.0), (2.0, 0.0)]);
        let route = plan(&scenario, &Scenario::START, Some(0.1));
        assert_eq!(*route.points().last().unwrap(), (2.0, 0.0));
        let clearance = (0..=200)
            .map(|i| route.point_at(route.length() * f64::from(i) / 200.0))
            .map(|p| {
                scenario
                    .obstacles
                    .iter()
                    .map(|c| c.surface_distance(p.0, p.1))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(clearance >= 0.1 - 0.05, "{clearance}");
        assert!(
            route.length() > 2.0 && route.length() < 3.0,
            "{}",
            route.length()
        );
    }

    #[test]
    fn options_out_of_range_name_the_key() {
        let bad = RouteOptions {
            waypoints: 0,
            ..RouteOptions::default()
        };
        let message = bad.validate().unwrap_err().to_string();
        assert!(message.contains("env.route.waypoints = 0"), "{message}");
        let bad = RouteOptions {
            spacing: f64::NAN,
            ..RouteOptions::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("spacing"));
        for radius in [0.0, 0.2, f64::NAN] {
            let bad = RouteOptions {
                no_path_radius: Some(radius),
                ..RouteOptions::default()
            };
            let message = bad.validate().unwrap_err().to_string();
            assert!(message.contains("env.route.no_path_radius"), "{message}");
        }
        assert!(RouteOptions::default().validate().is_ok());
    }
}
