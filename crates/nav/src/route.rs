//! A planned path with its arc length: where a robot is along it and which points lie ahead.
//!
//! A route is what a path-following controller keeps between replans. [`Route::project`] finds
//! the point of the path nearest to the robot (its progress, as an arc length, and how far off
//! the path it is), and [`Route::point_at`] the point a given arc length from the start, so the
//! points ahead of the robot are `point_at(progress + k · spacing)`.

use serde::{Deserialize, Serialize};

/// A polyline with the arc length at each vertex.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Route {
    points: Vec<(f64, f64)>,
    /// Arc length from the first point to each point [m].
    arc: Vec<f64>,
}

impl Route {
    /// The route along `points` (at least one; a single point is a route of length 0).
    ///
    /// # Panics
    /// If `points` is empty.
    pub fn new(points: Vec<(f64, f64)>) -> Route {
        assert!(!points.is_empty(), "a route needs at least one point");
        let mut arc = Vec::with_capacity(points.len());
        let mut s = 0.0;
        arc.push(s);
        for w in points.windows(2) {
            s += (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
            arc.push(s);
        }
        Route { points, arc }
    }

    /// The vertices.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// The total length [m].
    pub fn length(&self) -> f64 {
        *self.arc.last().expect("non-empty")
    }

    /// The point of the route nearest to `p`: its arc length from the start and its distance
    /// from `p`. Of equally near points the one farther along wins, so a robot standing where
    /// the path doubles back counts as having come further.
    pub fn project(&self, p: (f64, f64)) -> (f64, f64) {
        let mut best = (0.0, (p.0 - self.points[0].0).hypot(p.1 - self.points[0].1));
        for (i, w) in self.points.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            let t = if len2 > 0.0 {
                (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = (a.0 + t * dx, a.1 + t * dy);
            let d = (p.0 - q.0).hypot(p.1 - q.1);
            if d <= best.1 {
                best = (self.arc[i] + t * (self.arc[i + 1] - self.arc[i]), d);
            }
        }
        best
    }

    /// The point at arc length `s` from the start, clamped to the route's ends.
    pub fn point_at(&self, s: f64) -> (f64, f64) {
        let last = self.points.len() - 1;
        if s >= self.arc[last] {
            return self.points[last];
        }
        if s <= 0.0 {
            return self.points[0];
        }
        // The segment [arc[i], arc[i + 1]] holding s; arc[0] = 0 < s < arc[last].
        let i = self.arc.partition_point(|&a| a <= s) - 1;
        let (a, b) = (self.points[i], self.points[i + 1]);
        let t = (s - self.arc[i]) / (self.arc[i + 1] - self.arc[i]);
        (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (f64, f64), b: (f64, f64)) -> bool {
        (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12
    }

    #[test]
    fn points_along_an_l_shaped_route_and_beyond_its_ends() {
        let route = Route::new(vec![(0.0, 0.0), (1.0, 0.0), (1.0, 2.0)]);
        assert_eq!(route.length(), 3.0);
        assert!(close(route.point_at(0.5), (0.5, 0.0)));
        assert!(close(route.point_at(1.0), (1.0, 0.0)));
        assert!(close(route.point_at(2.25), (1.0, 1.25)));
        assert!(close(route.point_at(7.0), (1.0, 2.0)));
        assert!(close(route.point_at(-1.0), (0.0, 0.0)));
    }

    #[test]
    fn projection_finds_the_nearest_point_and_its_progress() {
        let route = Route::new(vec![(0.0, 0.0), (1.0, 0.0), (1.0, 2.0)]);
        let (s, d) = route.project((0.4, 0.3));
        assert!((s - 0.4).abs() < 1e-12 && (d - 0.3).abs() < 1e-12);
        let (s, d) = route.project((1.5, 1.0));
        assert!((s - 2.0).abs() < 1e-12 && (d - 0.5).abs() < 1e-12);
        // Behind the start and past the end: the end points.
        assert_eq!(route.project((-3.0, -4.0)), (0.0, 5.0));
        let (s, d) = route.project((1.0, 3.0));
        assert!((s - 3.0).abs() < 1e-12 && (d - 1.0).abs() < 1e-12);
        // Equally near to both legs (on the corner's bisector): the later one.
        let (s, _) = route.project((0.75, 0.25));
        assert!((s - 1.25).abs() < 1e-12, "{s}");
    }

    #[test]
    fn a_single_point_and_repeated_points_are_routes_of_their_length() {
        let route = Route::new(vec![(2.0, 1.0)]);
        assert_eq!(route.length(), 0.0);
        assert_eq!(route.point_at(0.3), (2.0, 1.0));
        assert_eq!(route.project((2.0, 2.0)), (0.0, 1.0));
        let route = Route::new(vec![(0.0, 0.0), (0.0, 0.0), (0.0, 1.0)]);
        assert!(close(route.point_at(0.5), (0.0, 0.5)));
        assert!(close(route.project((0.1, 0.5)), (0.5, 0.1)));
    }
}
