//! Piecewise quintic splines with position, velocity and acceleration at every knot.
//!
//! The walking engine describes each coordinate of the flying foot and of the trunk by such a
//! spline (thesis §3.3): a list of knots `(t, position, velocity, acceleration)`; between two
//! consecutive knots one quintic polynomial meets all six boundary conditions, so the curve is
//! C² wherever the knots say so. Knots closer in time than [`MIN_SEGMENT`] produce no segment
//! (the later knot starts the next segment), and evaluation clamps `t` to the knots' time span.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Knot pairs closer in time than this [s] produce no segment.
pub const MIN_SEGMENT: f64 = 1e-5;

/// A boundary condition of a spline: time, position, velocity and acceleration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Knot {
    /// Time [s].
    pub t: f64,
    /// Position (metres or radians).
    pub pos: f64,
    /// First derivative with respect to time.
    pub vel: f64,
    /// Second derivative with respect to time.
    pub acc: f64,
}

impl Knot {
    /// A knot with the given position and zero velocity and acceleration.
    pub const fn at_rest(t: f64, pos: f64) -> Self {
        Knot {
            t,
            pos,
            vel: 0.0,
            acc: 0.0,
        }
    }

    /// A knot with the given position and velocity and zero acceleration.
    pub const fn moving(t: f64, pos: f64, vel: f64) -> Self {
        Knot {
            t,
            pos,
            vel,
            acc: 0.0,
        }
    }

    /// A knot at time `t` carrying a full state (position, velocity, acceleration).
    pub const fn with_state(t: f64, state: State) -> Self {
        Knot {
            t,
            pos: state.pos,
            vel: state.vel,
            acc: state.acc,
        }
    }

    fn state(&self) -> State {
        State {
            pos: self.pos,
            vel: self.vel,
            acc: self.acc,
        }
    }
}

/// Position, velocity and acceleration of one coordinate at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Position.
    pub pos: f64,
    /// Velocity.
    pub vel: f64,
    /// Acceleration.
    pub acc: f64,
}

/// Why a spline could not be built.
#[derive(Debug, Error, PartialEq)]
pub enum SplineError {
    /// A spline needs at least one knot.
    #[error("a spline needs at least one knot")]
    NoKnots,
    /// A knot holds NaN or an infinity.
    #[error("knot {index} is not finite: {knot:?}")]
    NonFinite {
        /// Position of the knot in the list given.
        index: usize,
        /// The offending knot.
        knot: Knot,
    },
}

/// One quintic polynomial `p(τ) = Σ cᵢ τⁱ` on `τ ∈ [0, duration]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quintic {
    coeffs: [f64; 6],
}

impl Quintic {
    /// The unique quintic that starts in state `a` and reaches state `b` after `duration` > 0.
    pub fn fit(a: State, b: State, duration: f64) -> Self {
        let h = duration;
        let (h2, h3) = (h * h, h * h * h);
        let d = b.pos - a.pos;
        let c3 =
            (20.0 * d - (8.0 * b.vel + 12.0 * a.vel) * h - (3.0 * a.acc - b.acc) * h2) / (2.0 * h3);
        let c4 = (-30.0 * d + (14.0 * b.vel + 16.0 * a.vel) * h + (3.0 * a.acc - 2.0 * b.acc) * h2)
            / (2.0 * h3 * h);
        let c5 = (12.0 * d - 6.0 * (b.vel + a.vel) * h + (b.acc - a.acc) * h2) / (2.0 * h3 * h2);
        Quintic {
            coeffs: [a.pos, a.vel, 0.5 * a.acc, c3, c4, c5],
        }
    }

    /// Position, velocity and acceleration at `tau` (time since the polynomial's start).
    pub fn eval(&self, tau: f64) -> State {
        let [c0, c1, c2, c3, c4, c5] = self.coeffs;
        State {
            pos: c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5)))),
            vel: c1 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5))),
            acc: 2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5)),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct Segment {
    start: f64,
    end: f64,
    poly: Quintic,
}

/// A C²-smooth piecewise quintic spline through a list of knots.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmoothSpline {
    segments: Vec<Segment>,
    /// Used when there is no segment (all knots at one instant): the last knot.
    constant: Knot,
}

impl SmoothSpline {
    /// Builds the spline; knots are sorted by time (stably, so of two knots at one instant the
    /// one given later starts the following segment).
    pub fn new(knots: &[Knot]) -> Result<Self, SplineError> {
        if knots.is_empty() {
            return Err(SplineError::NoKnots);
        }
        if let Some((index, knot)) = knots.iter().enumerate().find(|(_, k)| {
            !(k.t.is_finite() && k.pos.is_finite() && k.vel.is_finite() && k.acc.is_finite())
        }) {
            return Err(SplineError::NonFinite { index, knot: *knot });
        }
        let mut sorted = knots.to_vec();
        sorted.sort_by(|a, b| a.t.total_cmp(&b.t));
        let segments = sorted
            .windows(2)
            .filter(|w| w[1].t - w[0].t >= MIN_SEGMENT)
            .map(|w| Segment {
                start: w[0].t,
                end: w[1].t,
                poly: Quintic::fit(w[0].state(), w[1].state(), w[1].t - w[0].t),
            })
            .collect();
        Ok(SmoothSpline {
            segments,
            constant: sorted[sorted.len() - 1],
        })
    }

    /// A spline that holds `pos` forever.
    pub fn constant(pos: f64) -> Self {
        SmoothSpline {
            segments: Vec::new(),
            constant: Knot::at_rest(0.0, pos),
        }
    }

    /// The state at time `t`, with `t` clamped to the time span of the segments.
    pub fn eval(&self, t: f64) -> State {
        let (Some(first), Some(last)) = (self.segments.first(), self.segments.last()) else {
            return self.constant.state();
        };
        let t = t.clamp(first.start, last.end);
        let seg = self.segments.iter().find(|s| t <= s.end).unwrap_or(last);
        seg.poly.eval(t - seg.start)
    }

    /// The position at time `t` (see [`SmoothSpline::eval`]).
    pub fn pos(&self, t: f64) -> f64 {
        self.eval(t).pos
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn quintic_meets_its_six_boundary_conditions() {
        let a = State {
            pos: 0.3,
            vel: -1.2,
            acc: 4.0,
        };
        let b = State {
            pos: -0.7,
            vel: 0.5,
            acc: -2.5,
        };
        for h in [1e-3, 0.1, 0.2547, 3.0] {
            let q = Quintic::fit(a, b, h);
            let s0 = q.eval(0.0);
            let s1 = q.eval(h);
            // Relative tolerance: the coefficients grow like 1/h⁵ for short segments.
            let tol = 1e-9 * (1.0 + 1.0 / h);
            assert!(close(s0.pos, a.pos, 1e-12) && close(s0.vel, a.vel, 1e-12));
            assert!(close(s0.acc, a.acc, 1e-12));
            assert!(close(s1.pos, b.pos, tol), "h={h} pos {}", s1.pos);
            assert!(close(s1.vel, b.vel, tol / h), "h={h} vel {}", s1.vel);
            assert!(close(s1.acc, b.acc, tol / (h * h)), "h={h} acc {}", s1.acc);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let q = Quintic::fit(
            State {
                pos: 0.0,
                vel: 0.4,
                acc: 0.0,
            },
            State {
                pos: 1.0,
                vel: -0.3,
                acc: 2.0,
            },
            0.5,
        );
        let e = 1e-6;
        for tau in [0.05, 0.2, 0.37] {
            let s = q.eval(tau);
            let (m, p) = (q.eval(tau - e), q.eval(tau + e));
            assert!(close(s.vel, (p.pos - m.pos) / (2.0 * e), 1e-7));
            assert!(close(s.acc, (p.vel - m.vel) / (2.0 * e), 1e-6));
        }
    }

    #[test]
    fn spline_passes_through_knots_and_is_c2_at_interior_knots() {
        let knots = [
            Knot::at_rest(0.0, 0.0),
            Knot::moving(0.1, 0.05, 0.3),
            Knot {
                t: 0.25,
                pos: 0.08,
                vel: -0.2,
                acc: 1.5,
            },
            Knot::at_rest(0.4, 0.0),
        ];
        let s = SmoothSpline::new(&knots).unwrap();
        for k in &knots {
            let st = s.eval(k.t);
            assert!(close(st.pos, k.pos, 1e-12), "pos at {}", k.t);
            assert!(close(st.vel, k.vel, 1e-9), "vel at {}", k.t);
            assert!(close(st.acc, k.acc, 1e-7), "acc at {}", k.t);
        }
        // Both sides of each interior knot agree in position, velocity and acceleration.
        let e = 1e-9;
        for k in &knots[1..3] {
            let (l, r) = (s.eval(k.t - e), s.eval(k.t + e));
            assert!(close(l.pos, r.pos, 1e-9) && close(l.vel, r.vel, 1e-6));
            assert!(close(l.acc, r.acc, 1e-4), "acc jump at {}", k.t);
        }
    }

    #[test]
    fn evaluation_clamps_to_the_knot_span() {
        let s =
            SmoothSpline::new(&[Knot::moving(1.0, 2.0, 1.0), Knot::moving(2.0, 3.0, 0.5)]).unwrap();
        assert_eq!(s.eval(-5.0), s.eval(1.0));
        assert_eq!(s.eval(9.0), s.eval(2.0));
        assert!(close(s.pos(9.0), 3.0, 1e-12));
    }

    #[test]
    fn knots_are_sorted_and_near_coincident_knots_make_a_step() {
        // Given out of order; the two knots at t = 0.5 make a jump from 1 to 2.
        let s = SmoothSpline::new(&[
            Knot::at_rest(1.0, 2.0),
            Knot::at_rest(0.0, 1.0),
            Knot::at_rest(0.5, 1.0),
            Knot::at_rest(0.5 + 0.5 * MIN_SEGMENT, 2.0),
        ])
        .unwrap();
        assert!(close(s.pos(0.25), 1.0, 1e-12));
        assert!(close(s.pos(0.75), 2.0, 1e-12));
    }

    #[test]
    fn single_knot_and_constant_splines_hold_their_value() {
        let s = SmoothSpline::new(&[Knot::moving(0.3, -0.2, 7.0)]).unwrap();
        assert_eq!(s.pos(-1.0), -0.2);
        assert_eq!(s.pos(10.0), -0.2);
        assert_eq!(SmoothSpline::constant(0.4).eval(3.0).vel, 0.0);
    }

    #[test]
    fn bad_knots_are_rejected() {
        assert_eq!(SmoothSpline::new(&[]), Err(SplineError::NoKnots));
        let bad = Knot::at_rest(0.1, f64::NAN);
        assert!(matches!(
            SmoothSpline::new(&[Knot::at_rest(0.0, 0.0), bad]),
            Err(SplineError::NonFinite { index: 1, .. })
        ));
    }
}
