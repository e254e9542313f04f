//! Scenarios of the footstep task: a goal pose, robot obstacles and a ball (spec §2, thesis §5.1).

use crate::seeding::EnvRng;
use rand::RngExt;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use walk::{Pose2, wrap_angle};

/// Radius of the robot for collisions and obstacle placement [m] (spec §2).
pub const ROBOT_RADIUS: f64 = 0.1;
/// Radius of the KidSize ball [m] (spec §2).
pub const BALL_RADIUS: f64 = 0.07;
/// Distance of the ball's centre ahead of the goal pose [m] (spec §2).
pub const BALL_AHEAD: f64 = 0.2;
/// Standard deviation of the goal position per axis [m] (thesis §5.1).
pub const GOAL_POSITION_SIGMA: f64 = 1.0;
/// Standard deviation of the goal heading [rad] (thesis §5.1).
pub const GOAL_HEADING_SIGMA: f64 = 1.5;
/// Robot obstacles placed around the start and around the goal, each (thesis §5.1).
pub const OBSTACLES_PER_SITE: usize = 3;
/// Standard deviation of an obstacle's offset from its site per axis [m] (thesis §5.1).
pub const OBSTACLE_OFFSET_SIGMA: f64 = 0.5;
/// Range of robot obstacle radii [m] (thesis §5.1).
pub const OBSTACLE_RADIUS_RANGE: (f64, f64) = (0.1, 0.3);

/// How far from the start (per axis) a scenario's goal, obstacles and ball may lie [m]: farther
/// than an evaluation episode of 100 s can walk (196 double steps of at most 2 × 0.156 m, 61 m).
/// Loading refuses more, so no scenario file can make a planner's buffers grow without bound.
pub const MAX_COORDINATE: f64 = 64.0;
/// The largest radius of a robot obstacle or the ball a scenario may have [m].
pub const MAX_RADIUS: f64 = 5.0;
/// The most robot obstacles a scenario may have (a generated one has 6).
pub const MAX_OBSTACLES: usize = 64;

/// A circular obstacle of a scenario: the navigation crate's circle.
pub use nav::Circle;

/// How sampled scenarios place their robot obstacles (`[env.layout]`): thesis §5.1's three
/// around each site at offsets ~ N(0, 0.5) by default. Training may ask for denser layouts, so
/// that the tight ones the thesis' distribution holds rarely come up often; evaluation sets are
/// always the thesis'.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObstacleLayout {
    /// Robot obstacles around the start and around the goal, each.
    pub per_site: usize,
    /// Standard deviation of an obstacle's offset from its site per axis [m].
    pub offset_sigma: f64,
}

impl Default for ObstacleLayout {
    /// Thesis §5.1: three per site, σ = 0.5 m.
    fn default() -> Self {
        ObstacleLayout {
            per_site: OBSTACLES_PER_SITE,
            offset_sigma: OBSTACLE_OFFSET_SIGMA,
        }
    }
}

impl ObstacleLayout {
    /// Checks the ranges; the error names the key, its value and what is allowed.
    pub fn validate(&self) -> Result<(), String> {
        if self.per_site > MAX_OBSTACLES / 2 {
            return Err(format!(
                "env.layout.per_site = {}: must be in 0..={}",
                self.per_site,
                MAX_OBSTACLES / 2
            ));
        }
        if !(self.offset_sigma > 0.0 && self.offset_sigma <= 5.0) {
            return Err(format!(
                "env.layout.offset_sigma = {}: must be in (0, 5] m",
                self.offset_sigma
            ));
        }
        Ok(())
    }
}

/// The rectangle a robot's body covers on the ground, as distances from its navigation pose
/// [m]: how far it reaches back, ahead, to the right and to the left. The 2D model's body is a
/// circle of [`ROBOT_RADIUS`]; the simulated robot's footprint is
/// [`crate::footstep3d::STANDING_FOOTPRINT`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// Reach behind the pose (−x) [m].
    pub back: f64,
    /// Reach ahead of the pose (+x) [m].
    pub front: f64,
    /// Reach to the right of the pose (−y) [m].
    pub right: f64,
    /// Reach to the left of the pose (+y) [m].
    pub left: f64,
}

impl Footprint {
    /// The distance between this footprint, placed at `pose`, and the surface of `circle` [m];
    /// negative where they overlap (then how far the circle's surface reaches into it, about).
    pub fn clearance(&self, pose: &Pose2, circle: &Circle) -> f64 {
        let c = pose.to_local(&Pose2::new(circle.x, circle.y, 0.0));
        // Signed distance from the circle's centre to the rectangle: per axis, how far outside
        // the nearer edge it lies (negative inside).
        let dx = (-self.back - c.x).max(c.x - self.front);
        let dy = (-self.right - c.y).max(c.y - self.left);
        let outside = dx.max(0.0).hypot(dy.max(0.0));
        let inside = dx.max(dy).min(0.0);
        outside + inside - circle.radius
    }
}

/// One episode's layout. The robot always starts standing at the origin with heading 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The navigation goal.
    pub goal: Pose2,
    /// Robot obstacles (the ball excluded).
    #[serde(default)]
    pub obstacles: Vec<Circle>,
    /// The ball, if any: an obstacle for collisions and rays, not for the obstacle reward.
    #[serde(default)]
    pub ball: Option<Circle>,
}

/// Why a scenario cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ScenarioProblem {
    /// The offending field, e.g. `obstacles[2].radius`.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

impl Scenario {
    /// The start pose of every episode.
    pub const START: Pose2 = Pose2::IDENTITY;

    /// A scenario with a goal and nothing else.
    pub fn open(goal: Pose2) -> Self {
        Scenario {
            goal,
            obstacles: Vec::new(),
            ball: None,
        }
    }

    /// The ball of a goal: radius 0.07, 0.2 ahead along the goal heading (spec §2).
    pub fn ball_for(goal: &Pose2) -> Circle {
        let p = goal.compose(&Pose2::new(BALL_AHEAD, 0.0, 0.0));
        Circle {
            x: p.x,
            y: p.y,
            radius: BALL_RADIUS,
        }
    }

    /// All circles a robot can hit: the obstacles, then the ball.
    pub fn circles(&self) -> impl Iterator<Item = &Circle> {
        self.obstacles.iter().chain(self.ball.as_ref())
    }

    /// How close the goal lies to a robot obstacle: the distance from the goal position to the
    /// nearest robot obstacle's surface [m], `None` without obstacles. Generated scenarios keep
    /// it above the robot radius; a goal within a few centimetres more is hard to reach for a
    /// robot body wider than the 2D model's torso circle.
    pub fn goal_obstacle_gap(&self) -> Option<f64> {
        self.obstacles
            .iter()
            .map(|c| c.surface_distance(self.goal.x, self.goal.y))
            .reduce(f64::min)
    }

    /// How far a body of `footprint` standing at `pose` is from the nearest robot obstacle
    /// ([`Footprint::clearance`], negative: it overlaps one), `None` without obstacles. The
    /// scenario generator keeps only the robot radius free round the start and the goal, so
    /// the simulated robot's body may overlap an obstacle at either.
    pub fn body_clearance(&self, pose: &Pose2, footprint: &Footprint) -> Option<f64> {
        self.obstacles
            .iter()
            .map(|c| footprint.clearance(pose, c))
            .reduce(f64::min)
    }

    /// Samples a scenario (spec §2, thesis §5.1): goal x, y ~ N(0, 1), θ ~ N(0, 1.5) wrapped;
    /// with obstacles, three robot obstacles around the start and three around the goal, each
    /// resampled while the start or the goal lies within its radius plus the robot radius, and
    /// the ball ahead of the goal. A goal whose ball would touch the robot at the start is
    /// resampled (the thesis leaves this open).
    pub fn sample(rng: &mut EnvRng, with_obstacles: bool) -> Scenario {
        Self::sample_laid_out(rng, with_obstacles.then(ObstacleLayout::default).as_ref())
    }

    /// [`Scenario::sample`] with the obstacles of `layout` (none: without obstacles or ball).
    pub fn sample_laid_out(rng: &mut EnvRng, layout: Option<&ObstacleLayout>) -> Scenario {
        loop {
            let goal = Pose2::new(
                GOAL_POSITION_SIGMA * rng.sample::<f64, _>(StandardNormal),
                GOAL_POSITION_SIGMA * rng.sample::<f64, _>(StandardNormal),
                wrap_angle(GOAL_HEADING_SIGMA * rng.sample::<f64, _>(StandardNormal)),
            );
            let Some(layout) = layout else {
                return Scenario::open(goal);
            };
            let ball = Self::ball_for(&goal);
            if ball.surface_distance(Self::START.x, Self::START.y) <= ROBOT_RADIUS {
                continue;
            }
            let sites = [Self::START, goal];
            let per_site = layout.per_site;
            let obstacles = (0..2 * per_site)
                .map(|k| sample_obstacle(rng, &sites[k / per_site], layout.offset_sigma, &sites))
                .collect();
            return Scenario {
                goal,
                obstacles,
                ball: Some(ball),
            };
        }
    }

    /// Checks that the scenario can be run: finite numbers, positive radii, and neither the
    /// start nor the goal within an obstacle's or the ball's radius plus the robot radius.
    pub fn check(&self) -> Result<(), ScenarioProblem> {
        let problem = |field: String, message: String| Err(ScenarioProblem { field, message });
        for (name, v) in [
            ("goal.x", self.goal.x),
            ("goal.y", self.goal.y),
            ("goal.theta", self.goal.theta),
        ] {
            if !v.is_finite() {
                return problem(name.into(), format!("{v} is not a finite number"));
            }
            if name != "goal.theta" && v.abs() > MAX_COORDINATE {
                return problem(
                    name.into(),
                    format!(
                        "{v} m is beyond the {MAX_COORDINATE} m a scenario may reach from the start \
                         (a 100 s episode walks at most 61 m)"
                    ),
                );
            }
        }
        if self.obstacles.len() > MAX_OBSTACLES {
            return problem(
                "obstacles".into(),
                format!(
                    "{} obstacles: a scenario may have at most {MAX_OBSTACLES}",
                    self.obstacles.len()
                ),
            );
        }
        let named = self
            .obstacles
            .iter()
            .enumerate()
            .map(|(i, c)| (format!("obstacles[{i}]"), c))
            .chain(self.ball.iter().map(|c| ("ball".to_string(), c)));
        for (name, c) in named {
            for (part, v) in [("x", c.x), ("y", c.y), ("radius", c.radius)] {
                if !v.is_finite() {
                    return problem(
                        format!("{name}.{part}"),
                        format!("{v} is not a finite number"),
                    );
                }
            }
            if c.radius <= 0.0 || c.radius > MAX_RADIUS {
                return problem(
                    format!("{name}.radius"),
                    format!("{} must be in (0, {MAX_RADIUS}] m", c.radius),
                );
            }
            for (part, v) in [("x", c.x), ("y", c.y)] {
                if v.abs() > MAX_COORDINATE {
                    return problem(
                        format!("{name}.{part}"),
                        format!("{v} m is beyond the {MAX_COORDINATE} m a scenario may reach"),
                    );
                }
            }
            for (site, p) in [("start", Self::START), ("goal", self.goal)] {
                let gap = c.surface_distance(p.x, p.y);
                if gap <= ROBOT_RADIUS {
                    return problem(
                        name.clone(),
                        format!(
                            "the {site} ({:.3}, {:.3}) is {gap:.3} m from its surface, within the \
                             robot radius {ROBOT_RADIUS} m: the scenario is impossible",
                            p.x, p.y
                        ),
                    );
                }
            }
        }
        Ok(())
    }
}

/// One robot obstacle around `site`, resampled until it leaves every site free (thesis §5.1).
fn sample_obstacle(rng: &mut EnvRng, site: &Pose2, sigma: f64, keep_free: &[Pose2]) -> Circle {
    let (lo, hi) = OBSTACLE_RADIUS_RANGE;
    loop {
        let radius = rng.random_range(lo..hi);
        let x = site.x + sigma * rng.sample::<f64, _>(StandardNormal);
        let y = site.y + sigma * rng.sample::<f64, _>(StandardNormal);
        let c = Circle { x, y, radius };
        if keep_free
            .iter()
            .all(|p| c.surface_distance(p.x, p.y) > ROBOT_RADIUS)
        {
            return c;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeding::rng_for;

    #[test]
    fn sampled_obstacles_never_cover_the_start_or_the_goal() {
        let mut rng = rng_for(7, 0);
        for _ in 0..2000 {
            let s = Scenario::sample(&mut rng, true);
            assert_eq!(s.obstacles.len(), 6);
            assert!(s.check().is_ok(), "{s:?}");
            for c in s.circles() {
                assert!(c.surface_distance(0.0, 0.0) > ROBOT_RADIUS);
                assert!(c.surface_distance(s.goal.x, s.goal.y) > ROBOT_RADIUS);
            }
            for c in &s.obstacles {
                assert!((0.1..0.3).contains(&c.radius));
            }
        }
    }

    #[test]
    fn a_denser_layout_places_more_obstacles_closer_and_the_default_is_the_thesis() {
        let dense = ObstacleLayout {
            per_site: 5,
            offset_sigma: 0.3,
        };
        let (mut a, mut b, mut c) = (rng_for(3, 0), rng_for(3, 0), rng_for(4, 0));
        let mut spread = [0.0; 2];
        for _ in 0..500 {
            let thesis = Scenario::sample(&mut a, true);
            assert_eq!(
                Scenario::sample_laid_out(&mut b, Some(&ObstacleLayout::default())),
                thesis
            );
            let s = Scenario::sample_laid_out(&mut c, Some(&dense));
            assert_eq!(s.obstacles.len(), 10);
            assert!(s.check().is_ok(), "{s:?}");
            // The first half sits round the start: mean distance from it.
            for (k, scenario) in [(0, &thesis), (1, &s)] {
                let half = scenario.obstacles.len() / 2;
                spread[k] += scenario.obstacles[..half]
                    .iter()
                    .map(|c| c.x.hypot(c.y))
                    .sum::<f64>()
                    / half as f64;
            }
        }
        assert!(spread[1] < 0.8 * spread[0], "{spread:?}");
        assert!(dense.validate().is_ok());
        let bad = ObstacleLayout {
            offset_sigma: 0.0,
            ..dense
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .contains("env.layout.offset_sigma = 0")
        );
    }

    #[test]
    fn goal_statistics_follow_the_thesis_distribution() {
        let mut rng = rng_for(11, 0);
        let n = 20_000;
        let goals: Vec<Pose2> = (0..n)
            .map(|_| Scenario::sample(&mut rng, false).goal)
            .collect();
        let mean = |f: &dyn Fn(&Pose2) -> f64| goals.iter().map(f).sum::<f64>() / n as f64;
        let (mx, my) = (mean(&|g| g.x), mean(&|g| g.y));
        let (sx, sy) = (mean(&|g| g.x * g.x).sqrt(), mean(&|g| g.y * g.y).sqrt());
        assert!(mx.abs() < 0.03 && my.abs() < 0.03, "{mx} {my}");
        assert!(
            (sx - 1.0).abs() < 0.03 && (sy - 1.0).abs() < 0.03,
            "{sx} {sy}"
        );
        // N(0, 1.5) wrapped into (−π, π]: P(|θ| < 1.5) ≈ 0.6827 is unaffected by the wrap.
        let within = goals.iter().filter(|g| g.theta.abs() < 1.5).count() as f64 / n as f64;
        assert!((within - 0.6827).abs() < 0.015, "{within}");
        assert!(
            goals
                .iter()
                .all(|g| g.theta > -std::f64::consts::PI && g.theta <= std::f64::consts::PI)
        );
    }

    #[test]
    fn the_goal_obstacle_gap_is_the_nearest_robot_obstacle_surface() {
        let mut s = Scenario::open(Pose2::new(1.0, 0.0, 0.0));
        assert_eq!(s.goal_obstacle_gap(), None);
        s.ball = Some(Scenario::ball_for(&s.goal));
        assert_eq!(
            s.goal_obstacle_gap(),
            None,
            "the ball is not a robot obstacle"
        );
        s.obstacles = vec![
            Circle {
                x: 1.0,
                y: 1.0,
                radius: 0.2,
            },
            Circle {
                x: 1.5,
                y: 0.0,
                radius: 0.3,
            },
        ];
        assert!((s.goal_obstacle_gap().unwrap() - 0.2).abs() < 1e-12);
    }

    #[test]
    fn a_footprint_clears_a_circle_by_the_gap_between_them() {
        let body = Footprint {
            back: 0.2,
            front: 0.1,
            right: 0.15,
            left: 0.05,
        };
        let circle = |x, y| Circle { x, y, radius: 0.1 };
        let near = |a: f64, b: f64| (a - b).abs() < 1e-12;
        let at_origin = Pose2::IDENTITY;
        // Straight ahead, behind, right and left: the gap to the edge on that side.
        assert!(near(body.clearance(&at_origin, &circle(0.5, 0.0)), 0.3));
        assert!(near(body.clearance(&at_origin, &circle(-0.5, 0.0)), 0.2));
        assert!(near(body.clearance(&at_origin, &circle(0.0, -0.5)), 0.25));
        assert!(near(body.clearance(&at_origin, &circle(0.0, 0.5)), 0.35));
        // Off a corner: the distance to the corner.
        let corner = body.clearance(&at_origin, &circle(0.4, 0.45));
        assert!(near(corner, 0.5 - 0.1), "{corner}");
        // Overlapping: negative, by how far the surface reaches in.
        assert!(near(body.clearance(&at_origin, &circle(0.15, 0.0)), -0.05));
        assert!(near(body.clearance(&at_origin, &circle(0.0, 0.0)), -0.15));
        // Placed elsewhere and turned: the circle 0.5 behind the turned pose.
        let turned = Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2);
        assert!(near(body.clearance(&turned, &circle(1.0, 0.5)), 0.2));
    }

    #[test]
    fn the_body_clearance_is_the_nearest_robot_obstacle_only() {
        let body = Footprint {
            back: 0.16,
            front: 0.13,
            right: 0.15,
            left: 0.15,
        };
        let mut s = Scenario::open(Pose2::new(1.0, 0.0, 0.0));
        s.ball = Some(Scenario::ball_for(&s.goal));
        assert_eq!(
            s.body_clearance(&s.goal, &body),
            None,
            "the ball is excluded"
        );
        s.obstacles = vec![
            Circle {
                x: 0.6,
                y: 0.0,
                radius: 0.2,
            },
            Circle {
                x: 1.0,
                y: 1.0,
                radius: 0.2,
            },
        ];
        let goal = s.body_clearance(&s.goal, &body).unwrap();
        assert!((goal - 0.04).abs() < 1e-12, "{goal}");
        let start = s.body_clearance(&Scenario::START, &body).unwrap();
        assert!((start - 0.27).abs() < 1e-12, "{start}");
    }

    #[test]
    fn ball_sits_ahead_of_the_goal() {
        let ball = Scenario::ball_for(&Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2));
        assert!((ball.x - 1.0).abs() < 1e-12 && (ball.y - 1.2).abs() < 1e-12);
        assert_eq!(ball.radius, BALL_RADIUS);
    }

    #[test]
    fn check_names_the_offending_field() {
        let mut s = Scenario::open(Pose2::new(1.0, 0.0, 0.0));
        s.obstacles.push(Circle {
            x: 3.0,
            y: 0.0,
            radius: 0.2,
        });
        s.obstacles.push(Circle {
            x: 0.0,
            y: 2.0,
            radius: -0.1,
        });
        assert_eq!(s.check().unwrap_err().field, "obstacles[1].radius");
        s.obstacles[1].radius = 0.1;
        s.ball = Some(Circle {
            x: 1.1,
            y: 0.0,
            radius: 0.07,
        });
        let err = s.check().unwrap_err();
        assert_eq!(err.field, "ball");
        assert!(err.message.contains("goal"), "{err}");
        s.ball = None;
        s.goal.theta = f64::NAN;
        assert_eq!(s.check().unwrap_err().field, "goal.theta");
    }
}
