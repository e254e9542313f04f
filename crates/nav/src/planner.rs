//! The global planner (thesis §4.2): Theta* (any-angle A*, Daniel et al. 2010) on the costmap,
//! with Lazy Theta* (Nash et al. 2010; nav2's `ThetaStarPlanner` is a lazy variant) and plain
//! 8-connected A* as options.
//!
//! Costs follow nav2's Theta* weights: a straight segment of length `l` whose cells have mean
//! normalised cost `c̄` (cell cost / 252) costs `l · (w_euc_cost + w_traversal_cost · c̄)`; the
//! heuristic is `w_heuristic_cost · w_euc_cost` times the straight-line distance. A segment is
//! traversable when every cell it touches (its supercover, corners included) is free, i.e. below
//! [`INSCRIBED`](crate::costmap::INSCRIBED); so a path never crosses an occupied cell, and
//! diagonal moves never cut a blocked corner.
//!
//! **Start or goal inside an inflated obstacle** (the case of thesis §6.2.2). nav2's planner
//! returns no path when the robot stands in an obstacle cell, and the robot then stops until
//! noise moves its estimate out (which is why the thesis' baseline did better with noise). We
//! decided to escape instead: if the start cell is not free, the path first goes straight to the
//! nearest free cell within `escape_radius` and is planned from there; likewise a goal inside an
//! inflated obstacle is approached through the free cell nearest to it, the last segment going
//! straight to the goal. Only if no free cell lies within `escape_radius` (or the start or goal is
//! off the map, or no path exists) is there no plan.
//!
//! **No path, found out early.** The goal's free cell often lies in a pocket between the ball
//! and an obstacle, cut off from the start; the search would then expand the start's whole
//! region (most of the map) every cycle. A flood fill from the goal runs alongside it, one cell
//! per expansion, and ends the search as soon as it has filled the goal's region without
//! meeting it. It never changes the order of expansion, so the paths found are the same.

mod grid;
#[cfg(test)]
mod oracle;
mod search;
#[cfg(test)]
mod tests;

use crate::costmap::{Cell, Costmap};
use grid::Lengths;
use search::{Key, NodeState};
use serde::{Deserialize, Serialize};
use std::collections::BinaryHeap;

/// The search algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algorithm {
    /// 8-connected A*: paths along grid edges and diagonals.
    AStar,
    /// Theta*: a node's parent may be its parent's parent when it sees it (any-angle).
    ThetaStar,
    /// Lazy Theta*: like Theta*, but the line of sight is checked only when a node is expanded.
    LazyThetaStar,
}

/// Parameters of the global planner.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerParams {
    /// The search algorithm.
    pub algorithm: Algorithm,
    /// Weight of the Euclidean length in a segment's cost.
    pub w_euc_cost: f64,
    /// Weight of the cells' mean normalised cost in a segment's cost (per metre).
    pub w_traversal_cost: f64,
    /// Factor on the Euclidean heuristic (1 keeps A* optimal).
    pub w_heuristic_cost: f64,
    /// How far the start or the goal may be from the nearest free cell [m] (module docs).
    pub escape_radius: f64,
}

impl PlannerParams {
    /// nav2 2022 Theta* settings of the Bit-Bots (`nav2_params.yaml`): weights 1, 2, 1; the
    /// lazy variant. The escape radius is ours (0.6 m: the widest inflation around a 0.3 m
    /// obstacle's surface at the reference robot radius).
    pub const REFERENCE: PlannerParams = PlannerParams {
        algorithm: Algorithm::LazyThetaStar,
        w_euc_cost: 1.0,
        w_traversal_cost: 2.0,
        w_heuristic_cost: 1.0,
        escape_radius: 0.6,
    };

    /// The planner of the baseline as tuned with `cli tune-baseline` (the baseline's `tuned`
    /// preset): the reference settings with a traversal weight of 4.62.
    pub const TUNED: PlannerParams = PlannerParams {
        w_traversal_cost: 4.62,
        ..PlannerParams::REFERENCE
    };
}

/// A polyline in world coordinates [m].
pub type Path = Vec<(f64, f64)>;

/// The length of a polyline [m].
pub fn path_length(path: &[(f64, f64)]) -> f64 {
    path.windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum()
}

/// Points every `step` metres along `path` from its first point, ending with its last point:
/// the path as the local planner reads it (nav2 interpolates Theta*'s vertices the same way).
pub fn densify(path: &[(f64, f64)], step: f64) -> Path {
    let Some(&first) = path.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut carry = 0.0; // distance travelled since the last emitted point
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let mut s = step - carry;
        while s < len {
            let t = s / len;
            out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
            s += step;
        }
        carry = len - (s - step);
    }
    let last = *path.last().expect("non-empty");
    if out.last() != Some(&last) {
        out.push(last);
    }
    out
}
/// The search's reusable buffers (sized to the largest map seen), so planning allocates nothing
/// once warm. Entries are valid only where their stamp equals the current search's.
#[derive(Debug, Default)]
pub struct Planner {
    /// Each cell's search state, together so that a visit touches one cache line.
    nodes: Vec<NodeState>,
    /// Cells the flood from the goal has reached.
    flooded: Vec<u32>,
    /// The flood's cells still to spread from.
    flood: Vec<u32>,
    search: u32,
    open: BinaryHeap<Key>,
    lengths: Lengths,
    /// Nodes expanded by the last search (for benchmarks and tests).
    pub expanded: usize,
}

impl Planner {
    /// A planner with empty buffers.
    pub fn new() -> Self {
        Planner::default()
    }

    /// Plans from `start` to `goal` (world points) on `map`: the path's vertices, beginning at
    /// `start` and ending at `goal`, or `None` if there is no plan (see the module docs).
    pub fn plan(
        &mut self,
        map: &Costmap,
        params: &PlannerParams,
        start: (f64, f64),
        goal: (f64, f64),
    ) -> Option<Path> {
        self.expanded = 0;
        let start_cell = map.cell_of(start.0, start.1)?;
        let goal_cell = map.cell_of(goal.0, goal.1)?;
        let from = nearest_free(map, start_cell, start, params.escape_radius)?;
        let to = nearest_free(map, goal_cell, goal, params.escape_radius)?;
        let cells = self.search(map, params, from, to)?;
        let mut path = Vec::with_capacity(cells.len() + 2);
        path.push(start);
        if from != start_cell {
            path.push(map.cell_centre(from));
        }
        if cells.len() > 2 {
            let interior = &cells[1..cells.len() - 1];
            path.extend(interior.iter().map(|&c| map.cell_centre(c)));
        }
        if to != goal_cell && from != to {
            path.push(map.cell_centre(to));
        }
        path.push(goal);
        Some(path)
    }
}

/// `cell` if it is free, else the free cell within `radius` nearest to `point`, if any.
fn nearest_free(map: &Costmap, cell: Cell, point: (f64, f64), radius: f64) -> Option<Cell> {
    if map.is_free(cell) {
        return Some(cell);
    }
    let reach = (radius / map.resolution()).ceil() as i64;
    let (nx, ny) = map.size();
    let mut best: Option<(Cell, f64)> = None;
    for dy in -reach..=reach {
        for dx in -reach..=reach {
            let (x, y) = (cell.0 as i64 + dx, cell.1 as i64 + dy);
            if x < 0 || y < 0 || x >= nx as i64 || y >= ny as i64 {
                continue;
            }
            let c = (x as usize, y as usize);
            let (cx, cy) = map.cell_centre(c);
            let d = (cx - point.0).hypot(cy - point.1);
            if d <= radius && map.is_free(c) && best.is_none_or(|(_, b)| d < b) {
                best = Some((c, d));
            }
        }
    }
    best.map(|(c, _)| c)
}
