//! Tests of the global planner: straight lines in the open, clearance, escapes, and the
//! search against the straightforward one of [`super::oracle`] on generated scenarios.

use super::*;
use crate::Circle;
use crate::costmap::{CostmapParams, INSCRIBED, LETHAL};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;

/// `n` layouts like the footstep task's (thesis §5.1): a goal position ~ N(0, 1) per axis, three
/// obstacles of radius U(0.1, 0.3) around the start and three around the goal at offsets
/// ~ N(0, 0.5), each clear of both by 0.1 m, and a ball of radius 0.07 0.2 m beyond the goal
/// (here along the line from the start).
fn layouts(n: usize, seed: u64) -> Vec<((f64, f64), Vec<Circle>)> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let normal = move |rng: &mut Xoshiro256PlusPlus, sigma: f64| {
        sigma * rng.sample::<f64, _>(StandardNormal)
    };
    (0..n)
        .map(|_| {
            let goal = (normal(&mut rng, 1.0), normal(&mut rng, 1.0));
            let mut circles = Vec::new();
            for site in [(0.0, 0.0), goal, (0.0, 0.0), goal, (0.0, 0.0), goal] {
                loop {
                    let c = Circle {
                        x: site.0 + normal(&mut rng, 0.5),
                        y: site.1 + normal(&mut rng, 0.5),
                        radius: rng.random_range(0.1..0.3),
                    };
                    if [(0.0, 0.0), goal]
                        .iter()
                        .all(|p| c.surface_distance(p.0, p.1) > 0.1)
                    {
                        circles.push(c);
                        break;
                    }
                }
            }
            let heading = goal.1.atan2(goal.0);
            circles.push(Circle {
                x: goal.0 + 0.2 * heading.cos(),
                y: goal.1 + 0.2 * heading.sin(),
                radius: 0.07,
            });
            (goal, circles)
        })
        .collect()
}

/// A 4 × 4 m map at 0.05 m without inflation beyond the obstacles themselves.
fn bare_params() -> CostmapParams {
    CostmapParams {
        resolution: 0.05,
        width: 4.0,
        height: 4.0,
        robot_radius: 0.0,
        inflation_radius: 0.0,
        cost_scaling_factor: 3.0,
    }
}

fn geometric(algorithm: Algorithm) -> PlannerParams {
    PlannerParams {
        algorithm,
        w_euc_cost: 1.0,
        w_traversal_cost: 0.0,
        w_heuristic_cost: 1.0,
        escape_radius: 0.3,
    }
}

const ALL: [Algorithm; 3] = [
    Algorithm::AStar,
    Algorithm::ThetaStar,
    Algorithm::LazyThetaStar,
];

/// Every cell each segment of `path` touches is free.
fn assert_clear(map: &Costmap, path: &[(f64, f64)]) {
    for p in densify(path, 0.005) {
        assert!(map.cost_at(p.0, p.1) < INSCRIBED, "{p:?} is occupied");
    }
}

#[test]
fn theta_star_crosses_an_open_field_in_a_straight_line() {
    let map = Costmap::empty(&bare_params(), (0.0, 0.0));
    let (start, goal): ((f64, f64), (f64, f64)) = ((-1.5, -0.8), (1.3, 1.1));
    let straight: f64 = (goal.0 - start.0).hypot(goal.1 - start.1);
    for algorithm in [Algorithm::ThetaStar, Algorithm::LazyThetaStar] {
        let path = Planner::new()
            .plan(&map, &geometric(algorithm), start, goal)
            .unwrap();
        assert_eq!(path.len(), 2, "{algorithm:?}: {path:?}");
        assert!((path_length(&path) - straight).abs() < 1e-12);
    }
    // A* on the same grid zig-zags along edges and diagonals: longer.
    let a = Planner::new()
        .plan(&map, &geometric(Algorithm::AStar), start, goal)
        .unwrap();
    assert!(path_length(&a) > straight + 0.1, "{}", path_length(&a));
}

#[test]
fn around_one_obstacle_theta_star_is_no_longer_than_a_star_and_stays_clear() {
    let obstacle = Circle {
        x: 0.0,
        y: 0.05,
        radius: 0.5,
    };
    let map = Costmap::build(&bare_params(), (0.0, 0.0), [&obstacle]);
    let (start, goal) = ((-1.5, 0.0), (1.5, 0.1));
    let mut planner = Planner::new();
    let a_star = planner
        .plan(&map, &geometric(Algorithm::AStar), start, goal)
        .unwrap();
    assert_clear(&map, &a_star);
    // The shortest way round a circle of radius 0.5 from 1.5 away: two tangents and an arc.
    let tangent = (1.5f64 * 1.5 - 0.25).sqrt();
    let arc = 0.5 * (std::f64::consts::PI - 2.0 * (0.5f64 / 1.5).acos());
    let lower_bound = 2.0 * tangent + arc - 0.05;
    for algorithm in [Algorithm::ThetaStar, Algorithm::LazyThetaStar] {
        let path = planner
            .plan(&map, &geometric(algorithm), start, goal)
            .unwrap();
        assert_clear(&map, &path);
        let (len, a_len) = (path_length(&path), path_length(&a_star));
        assert!(len <= a_len, "{algorithm:?}: {len} > A* {a_len}");
        assert!(len > lower_bound, "{algorithm:?}: {len} < {lower_bound}");
        assert!(len < lower_bound + 0.2, "{algorithm:?}: {len}");
        assert!(path.len() > 2, "it must bend round the obstacle");
    }
}

#[test]
fn traversal_cost_keeps_paths_away_from_obstacles() {
    let obstacle = Circle {
        x: 0.0,
        y: 0.0,
        radius: 0.3,
    };
    let params = CostmapParams {
        inflation_radius: 1.0,
        robot_radius: 0.1,
        ..bare_params()
    };
    let map = Costmap::build(&params, (0.0, 0.0), [&obstacle]);
    let clearance = |path: &[(f64, f64)]| {
        densify(path, 0.01)
            .iter()
            .map(|p| obstacle.surface_distance(p.0, p.1))
            .fold(f64::INFINITY, f64::min)
    };
    let mut planner = Planner::new();
    let (start, goal) = ((-1.5, 0.0), (1.5, 0.0));
    let short = planner
        .plan(&map, &geometric(Algorithm::ThetaStar), start, goal)
        .unwrap();
    let cautious = PlannerParams {
        w_traversal_cost: 2.0,
        ..geometric(Algorithm::ThetaStar)
    };
    let wide = planner.plan(&map, &cautious, start, goal).unwrap();
    assert!(clearance(&short) >= 0.1 - 0.04);
    let (near, far) = (clearance(&short), clearance(&wide));
    assert!(far > near + 0.02, "{near} {far} {short:?} {wide:?}");
    assert!(path_length(&wide) > path_length(&short));
}

#[test]
fn no_path_through_a_wall_and_escape_from_an_inflated_start() {
    let params = bare_params();
    let mut map = Costmap::empty(&params, (0.0, 0.0));
    let (nx, ny) = map.size();
    for row in 0..ny {
        map.set_cost((nx / 2, row), LETHAL);
    }
    for algorithm in ALL {
        let p = Planner::new().plan(&map, &geometric(algorithm), (-1.0, 0.0), (1.0, 0.0));
        assert_eq!(p, None, "{algorithm:?}");
    }
    // Start inside an inflated obstacle: the path leaves it by the nearest free cell.
    let obstacle = Circle {
        x: 0.0,
        y: 0.0,
        radius: 0.2,
    };
    let inflated = CostmapParams {
        robot_radius: 0.2,
        inflation_radius: 0.3,
        ..params
    };
    let map = Costmap::build(&inflated, (0.0, 0.0), [&obstacle]);
    let start = (0.0, 0.35); // 0.15 from the surface: inside the robot radius
    assert!(map.cost_at(start.0, start.1) >= INSCRIBED);
    for algorithm in ALL {
        let path = Planner::new()
            .plan(&map, &geometric(algorithm), start, (0.0, 1.5))
            .unwrap();
        assert_eq!(path[0], start);
        let exit = path[1];
        assert!(map.cost_at(exit.0, exit.1) < INSCRIBED);
        assert!((exit.1 - 0.425).abs() < 0.03, "{exit:?}");
        assert_clear(&map, &path[1..]);
        assert_eq!(*path.last().unwrap(), (0.0, 1.5));
    }
    // Beyond the escape radius there is no plan.
    let stuck = PlannerParams {
        escape_radius: 0.02,
        ..geometric(Algorithm::ThetaStar)
    };
    assert_eq!(Planner::new().plan(&map, &stuck, start, (0.0, 1.5)), None);
}

#[test]
fn the_search_finds_the_straightforward_searchs_paths_on_generated_scenarios() {
    // Both presets' maps of 200 scenarios with obstacles, every algorithm, planned from the
    // start and from half-way to the goal: the same cells and, where there is a path, the
    // same expansions (the same order); where there is none, never more expansions.
    let layouts = layouts(200, 7);
    let mut planner = Planner::new();
    let (mut solved, mut unsolvable, mut cut_short) = (0, 0, 0);
    let presets = [
        (CostmapParams::TUNED, PlannerParams::TUNED),
        (CostmapParams::REFERENCE, PlannerParams::REFERENCE),
    ];
    for (costmap, preset) in presets {
        for (goal, circles) in &layouts {
            let goal = *goal;
            let map = Costmap::build(&costmap, (0.5 * goal.0, 0.5 * goal.1), circles);
            for algorithm in ALL {
                let params = PlannerParams {
                    algorithm,
                    ..preset
                };
                for start in [(0.0, 0.0), (0.5 * goal.0, 0.5 * goal.1)] {
                    let free = |p: (f64, f64)| {
                        let cell = map.cell_of(p.0, p.1)?;
                        nearest_free(&map, cell, p, params.escape_radius)
                    };
                    let (Some(from), Some(to)) = (free(start), free(goal)) else {
                        continue;
                    };
                    let (expected, expanded) = oracle::search(&map, &params, from, to);
                    let cells = planner.search(&map, &params, from, to);
                    assert_eq!(cells, expected, "{algorithm:?} {goal:?} from {start:?}");
                    if cells.is_some() {
                        assert_eq!(planner.expanded, expanded, "{algorithm:?} {goal:?}");
                        solved += 1;
                    } else {
                        assert!(planner.expanded <= expanded);
                        unsolvable += 1;
                        if planner.expanded * 10 < expanded {
                            cut_short += 1;
                        }
                    }
                }
            }
        }
    }
    assert!(solved > 2000, "{solved}");
    // Goals in small pockets (between the ball and an obstacle) are found out early.
    assert!(
        unsolvable > 20 && cut_short > 10,
        "{unsolvable} {cut_short}"
    );
}

#[test]
fn densify_samples_the_polyline_evenly() {
    let path = vec![(0.0, 0.0), (1.0, 0.0), (1.0, 0.52)];
    let d = densify(&path, 0.1);
    assert_eq!(d.first(), Some(&(0.0, 0.0)));
    assert_eq!(d.last(), Some(&(1.0, 0.52)));
    for w in d.windows(2).take(d.len() - 2) {
        // Consecutive points are 0.1 apart along the path (less across the corner).
        let gap = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
        assert!(gap <= 0.1 + 1e-9 && gap > 0.07, "{gap}");
    }
    assert_eq!(d.len(), 17);
    assert!(densify(&[], 0.1).is_empty());
}
