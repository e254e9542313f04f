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

use crate::costmap::{Cell, Costmap, INSCRIBED, MAX_NON_OBSTACLE};
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

#[cfg(test)]
mod oracle;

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

/// An entry of the open list: ordered so that the heap pops the smallest `f`, ties broken by the
/// larger `g` (deeper first), then by the index, so the search is deterministic. The order is
/// on integers, which the heap compares faster than floats: `f` and `g` are sums of
/// non-negative terms, and the bits of non-negative floats order as the floats do (`+ 0.0`
/// turns a −0 from a zero heuristic weight into +0, which `total_cmp` would put below it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Key {
    f: u64,
    g: u64,
    index: u32,
}

impl Key {
    fn new(f: f64, g: f64, index: u32) -> Self {
        debug_assert!(f >= 0.0 && g >= 0.0, "f {f}, g {g}");
        Key {
            f: (f + 0.0).to_bits(),
            g: (g + 0.0).to_bits(),
            index,
        }
    }

    fn g(&self) -> f64 {
        f64::from_bits(self.g)
    }
}

impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Key {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .cmp(&self.f)
            .then(self.g.cmp(&other.g))
            .then(other.index.cmp(&self.index))
    }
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

/// One cell's search state (24 bytes, so that the states of a search's neighbourhood stay in
/// cache); valid only where its mark is the current search's.
#[derive(Clone, Copy, Debug, Default)]
struct NodeState {
    /// The cost-to-come.
    g: f64,
    /// The heuristic, computed once when the cell is first seen.
    h: f64,
    parent: u32,
    /// `2 · search` once the search has seen (opened) the cell, `2 · search + 1` once it has
    /// expanded (closed) it; anything else: not seen by this search.
    mark: u32,
}

impl NodeState {
    fn seen(&self, search: u32) -> bool {
        self.mark >> 1 == search
    }

    fn closed(&self, search: u32) -> bool {
        self.mark == 2 * search + 1
    }
}

/// `f64::hypot(dx, dy)` for every offset (dx, dy) between two cells of a map up to the size
/// seen, so that a search's distances are look-ups with the very values `hypot` gives.
#[derive(Debug, Default)]
struct Lengths {
    width: usize,
    height: usize,
    table: Vec<f64>,
}

impl Lengths {
    /// Makes the table cover a map of `nx` × `ny` cells.
    fn cover(&mut self, nx: usize, ny: usize) {
        if nx <= self.width && ny <= self.height {
            return;
        }
        self.width = self.width.max(nx);
        self.height = self.height.max(ny);
        self.table = (0..self.height)
            .flat_map(|dy| (0..self.width).map(move |dx| (dx as f64).hypot(dy as f64)))
            .collect();
    }

    /// The length of the offset between cells `a` and `b` [cells].
    fn between(&self, a: Cell, b: Cell) -> f64 {
        self.table[a.1.abs_diff(b.1) * self.width + a.0.abs_diff(b.0)]
    }
}

/// The view of one search: the map's costs, weights and the goal cell.
struct Search<'a> {
    lengths: &'a Lengths,
    costs: &'a [u8],
    nx: usize,
    ny: usize,
    resolution: f64,
    params: &'a PlannerParams,
    goal: Cell,
    /// The length of the step to each of the [`NEIGHBOURS`] [m].
    step_length: [f64; 8],
}

impl<'a> Search<'a> {
    fn new(map: &'a Costmap, lengths: &'a Lengths, params: &'a PlannerParams, goal: Cell) -> Self {
        let (nx, ny) = map.size();
        let resolution = map.resolution();
        Search {
            lengths,
            costs: map.costs(),
            nx,
            ny,
            resolution,
            params,
            goal,
            step_length: NEIGHBOURS.map(|(dx, dy)| (dx as f64).hypot(dy as f64) * resolution),
        }
    }

    fn cell(&self, index: u32) -> Cell {
        (index as usize % self.nx, index as usize / self.nx)
    }

    fn index(&self, cell: Cell) -> u32 {
        (cell.1 * self.nx + cell.0) as u32
    }

    fn is_free(&self, index: usize) -> bool {
        self.costs[index] < INSCRIBED
    }

    /// The neighbour of `cell` in direction `k` of [`NEIGHBOURS`], if it lies on the map.
    fn neighbour(&self, cell: Cell, k: usize) -> Option<Cell> {
        let (dx, dy) = NEIGHBOURS[k];
        // Below 0 wraps round to a huge index, off the map like one past the last.
        let x = cell.0.wrapping_add_signed(dx as isize);
        let y = cell.1.wrapping_add_signed(dy as isize);
        (x < self.nx && y < self.ny).then_some((x, y))
    }

    fn distance(&self, a: Cell, b: Cell) -> f64 {
        self.lengths.between(a, b) * self.resolution
    }

    fn heuristic(&self, c: Cell) -> f64 {
        self.params.w_heuristic_cost * self.params.w_euc_cost * self.distance(c, self.goal)
    }

    /// The cost of a segment of `length` whose cells' costs add up to `sum` over `count` cells.
    fn cost(&self, length: f64, sum: u32, count: u32) -> f64 {
        let mean = f64::from(sum) / (f64::from(count) * f64::from(MAX_NON_OBSTACLE));
        length * (self.params.w_euc_cost + self.params.w_traversal_cost * mean)
    }

    /// The cost of the straight segment a → b between cell centres, or `None` if it touches a
    /// cell that is not free. The cells touched are its supercover: every cell the line passes
    /// through, and both cells beside a grid corner it passes exactly through. The walk steps
    /// on cell indices and sums the costs as integers (exactly the floating-point sum).
    fn segment_cost(&self, a: Cell, b: Cell) -> Option<f64> {
        let (dx, dy) = (b.0 as i64 - a.0 as i64, b.1 as i64 - a.1 as i64);
        let (nx, ny) = (dx.abs(), dy.abs());
        let (step_x, step_y) = (
            dx.signum() as isize,
            dy.signum() as isize * self.nx as isize,
        );
        let mut i = a.1 * self.nx + a.0;
        let first = self.costs[i];
        if first >= INSCRIBED {
            return None;
        }
        let (mut sum, mut count) = (u32::from(first), 1u32);
        // The sign of (1 + 2·ix)·ny − (1 + 2·iy)·nx says which side line the segment crosses next.
        let mut decision = ny - nx;
        let (mut ix, mut iy) = (0, 0);
        while ix < nx || iy < ny {
            if decision == 0 {
                let side_x = self.costs[i.wrapping_add_signed(step_x)];
                let side_y = self.costs[i.wrapping_add_signed(step_y)];
                if side_x >= INSCRIBED || side_y >= INSCRIBED {
                    return None;
                }
                sum += u32::from(side_x) + u32::from(side_y);
                count += 2;
                i = i.wrapping_add_signed(step_x + step_y);
                decision += 2 * ny - 2 * nx;
                ix += 1;
                iy += 1;
            } else if decision < 0 {
                i = i.wrapping_add_signed(step_x);
                decision += 2 * ny;
                ix += 1;
            } else {
                i = i.wrapping_add_signed(step_y);
                decision -= 2 * nx;
                iy += 1;
            }
            let c = self.costs[i];
            if c >= INSCRIBED {
                return None;
            }
            sum += u32::from(c);
            count += 1;
        }
        Some(self.cost(self.distance(a, b), sum, count))
    }

    /// The cost of the step from the free `cell` to its free neighbour in direction `k`, or
    /// `None` if it is a diagonal step past a cell that is not free (the segment's supercover
    /// holds both cells beside the corner).
    fn step_cost(&self, cell: Cell, k: usize) -> Option<f64> {
        let (dx, dy) = NEIGHBOURS[k];
        let i = cell.1 * self.nx + cell.0;
        let side_x = i.wrapping_add_signed(dx as isize);
        let side_y = i.wrapping_add_signed(dy as isize * self.nx as isize);
        let next = side_x.wrapping_add_signed(dy as isize * self.nx as isize);
        let ends = u32::from(self.costs[i]) + u32::from(self.costs[next]);
        if dx == 0 || dy == 0 {
            return Some(self.cost(self.step_length[k], ends, 2));
        }
        let (a, b) = (self.costs[side_x], self.costs[side_y]);
        (a < INSCRIBED && b < INSCRIBED).then(|| {
            let sum = ends + u32::from(a) + u32::from(b);
            self.cost(self.step_length[k], sum, 4)
        })
    }

    /// Whether the step from `cell` in direction `k` is clear, given that both ends are free.
    fn step_clear(&self, cell: Cell, k: usize) -> bool {
        let (dx, dy) = NEIGHBOURS[k];
        let i = cell.1 * self.nx + cell.0;
        dx == 0
            || dy == 0
            || (self.is_free(i.wrapping_add_signed(dx as isize))
                && self.is_free(i.wrapping_add_signed(dy as isize * self.nx as isize)))
    }

    /// An optimistic segment cost from the end cells only (Lazy Theta*'s guess, checked later).
    fn guessed_cost(&self, a: Cell, b: Cell) -> f64 {
        let ends =
            u32::from(self.costs[a.1 * self.nx + a.0]) + u32::from(self.costs[b.1 * self.nx + b.0]);
        self.cost(self.distance(a, b), ends, 2)
    }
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

    fn reset(&mut self, cells: usize) {
        if self.nodes.len() < cells {
            self.nodes.resize(cells, NodeState::default());
            self.flooded.resize(cells, 0);
        }
        // Marks hold twice the search's number: start again before that overflows.
        self.search += 1;
        if self.search > u32::MAX / 2 - 1 {
            self.nodes.fill(NodeState::default());
            self.flooded.fill(0);
            self.search = 1;
        }
        self.open.clear();
        self.flood.clear();
        self.expanded = 0;
    }

    /// The cells of the cheapest path from `from` to `goal`, both free.
    ///
    /// A cell is reachable exactly when it lies in the start's 4-connected region of free cells
    /// (every segment's supercover is such a chain, and every free edge-neighbour of an expanded
    /// cell is opened), so an unreachable goal would have the search expand that whole region:
    /// most of the map. Alongside the search, one cell per expansion, a flood fill spreads from
    /// the goal through free edge-neighbours; once it touches a cell the search has seen, the
    /// two regions are one and it stops; if it runs out of cells first, the goal's region is
    /// closed off from the start and there is no path. It reads nothing the search writes but
    /// the seen marks, so it never changes the order of expansion nor the path found.
    fn search(
        &mut self,
        map: &Costmap,
        params: &PlannerParams,
        from: Cell,
        goal: Cell,
    ) -> Option<Vec<Cell>> {
        let (nx, ny) = map.size();
        self.reset(nx * ny);
        // The table moves out for the search, which borrows it while updating the buffers.
        let mut lengths = std::mem::take(&mut self.lengths);
        lengths.cover(nx, ny);
        let s = Search::new(map, &lengths, params, goal);
        let cells = self.run(&s, from);
        self.lengths = lengths;
        cells
    }

    /// [`Planner::search`] on the prepared view and buffers.
    fn run(&mut self, s: &Search<'_>, from: Cell) -> Option<Vec<Cell>> {
        let (params, goal) = (s.params, s.goal);
        let lazy = params.algorithm == Algorithm::LazyThetaStar;
        let stamp = self.search;
        let start = s.index(from);
        self.nodes[start as usize].g = 0.0;
        self.nodes[start as usize].parent = start;
        self.nodes[start as usize].mark = 2 * stamp;
        self.open.push(Key::new(s.heuristic(from), 0.0, start));
        let mut flooding = true;
        let goal_index = s.index(goal);
        self.flooded[goal_index as usize] = stamp;
        self.flood.push(goal_index);
        while let Some(key) = self.open.pop() {
            let (index, i) = (key.index, key.index as usize);
            if self.nodes[i].closed(stamp) || key.g() > self.nodes[i].g {
                continue;
            }
            let cell = s.cell(index);
            if lazy {
                self.settle_lazy(s, index);
            }
            self.nodes[i].mark = 2 * stamp + 1;
            self.expanded += 1;
            if cell == goal {
                return Some(self.trace(s, index));
            }
            let parent = self.nodes[i].parent;
            let node = Node {
                index,
                cell,
                g: self.nodes[i].g,
                parent,
                parent_cell: s.cell(parent),
                parent_g: self.nodes[parent as usize].g,
            };
            for k in 0..NEIGHBOURS.len() {
                let Some(next) = s.neighbour(cell, k) else {
                    continue;
                };
                let j = s.index(next);
                let ju = j as usize;
                if self.nodes[ju].closed(stamp) || !s.is_free(ju) {
                    continue;
                }
                let seen = self.nodes[ju].seen(stamp);
                // Lazy Theta*: a neighbour that already has this parent got it from the same
                // guess, so it would get the same cost again: skip the guess. (Next to the
                // parent it may instead have got the step from it, which can cost more.)
                if lazy
                    && seen
                    && parent != index
                    && self.nodes[ju].parent == parent
                    && !adjacent(node.parent_cell, next)
                {
                    continue;
                }
                let Some((parent, g_next)) = relax(s, &node, k, next) else {
                    continue;
                };
                if !seen {
                    self.nodes[ju].mark = 2 * stamp;
                    self.nodes[ju].h = s.heuristic(next);
                } else if g_next >= self.nodes[ju].g {
                    continue;
                }
                self.nodes[ju].g = g_next;
                self.nodes[ju].parent = parent;
                self.open
                    .push(Key::new(g_next + self.nodes[ju].h, g_next, j));
            }
            if flooding {
                match self.spread_flood(s) {
                    Flood::Spreading => {}
                    Flood::Met => flooding = false,
                    Flood::Exhausted => return None,
                }
            }
        }
        None
    }

    /// One step of the flood from the goal (see [`Planner::search`]).
    fn spread_flood(&mut self, s: &Search<'_>) -> Flood {
        let stamp = self.search;
        let Some(index) = self.flood.pop() else {
            return Flood::Exhausted;
        };
        if self.nodes[index as usize].seen(stamp) {
            return Flood::Met;
        }
        let cell = s.cell(index);
        // The four edge-neighbours: the first four of NEIGHBOURS.
        for k in 0..4 {
            if let Some(next) = s.neighbour(cell, k) {
                let j = s.index(next);
                if self.flooded[j as usize] != stamp && s.is_free(j as usize) {
                    self.flooded[j as usize] = stamp;
                    self.flood.push(j);
                }
            }
        }
        if self.flood.is_empty() {
            Flood::Exhausted
        } else {
            Flood::Spreading
        }
    }

    /// Lazy Theta*'s check on expansion: if the assumed parent is not in sight, take the best
    /// expanded neighbour as parent; either way the cost-to-come becomes exact.
    fn settle_lazy(&mut self, s: &Search<'_>, node: u32) {
        let i = node as usize;
        let p = self.nodes[i].parent;
        if p == node {
            return;
        }
        let cell = s.cell(node);
        if let Some(c) = s.segment_cost(s.cell(p), cell) {
            self.nodes[i].g = self.nodes[p as usize].g + c;
            return;
        }
        let mut best: Option<(u32, f64)> = None;
        for k in 0..NEIGHBOURS.len() {
            let Some(n) = s.neighbour(cell, k) else {
                continue;
            };
            let j = s.index(n);
            if !self.nodes[j as usize].closed(self.search) {
                continue;
            }
            // The step from the neighbour is the step towards it, reversed: the same cells.
            if let Some(c) = s.step_cost(cell, k) {
                let g = self.nodes[j as usize].g + c;
                if best.is_none_or(|(_, b)| g < b) {
                    best = Some((j, g));
                }
            }
        }
        // The node was opened from an expanded neighbour with a clear step to it, so there is
        // always a best one.
        if let Some((parent, g)) = best {
            self.nodes[i].parent = parent;
            self.nodes[i].g = g;
        }
    }

    fn trace(&self, s: &Search<'_>, mut index: u32) -> Vec<Cell> {
        let mut cells = vec![s.cell(index)];
        while self.nodes[index as usize].parent != index {
            index = self.nodes[index as usize].parent;
            cells.push(s.cell(index));
        }
        cells.reverse();
        cells
    }
}

/// The expanded node as its neighbours are relaxed.
struct Node {
    index: u32,
    cell: Cell,
    /// Its cost-to-come.
    g: f64,
    parent: u32,
    parent_cell: Cell,
    /// The parent's cost-to-come.
    parent_g: f64,
}

/// The parent and cost-to-come `next`, the neighbour of `node` in direction `k`, would get
/// when reached from it.
fn relax(s: &Search<'_>, node: &Node, k: usize, next: Cell) -> Option<(u32, f64)> {
    let through_node = || s.step_cost(node.cell, k).map(|c| (node.index, node.g + c));
    let has_parent = node.parent != node.index;
    match s.params.algorithm {
        Algorithm::AStar => through_node(),
        Algorithm::ThetaStar if has_parent => match s.segment_cost(node.parent_cell, next) {
            Some(c) => Some((node.parent, node.parent_g + c)),
            None => through_node(),
        },
        Algorithm::ThetaStar => through_node(),
        // The step from the node itself must be clear: it is the fallback on expansion.
        Algorithm::LazyThetaStar if has_parent => s.step_clear(node.cell, k).then(|| {
            let c = s.guessed_cost(node.parent_cell, next);
            (node.parent, node.parent_g + c)
        }),
        Algorithm::LazyThetaStar => through_node(),
    }
}

/// Whether two cells are the same or neighbours.
fn adjacent(a: Cell, b: Cell) -> bool {
    a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1
}

/// The state of the flood from the goal after one step.
enum Flood {
    /// Cells are left to spread from.
    Spreading,
    /// It reached a cell the search has seen: the goal is reachable.
    Met,
    /// It filled the goal's region without meeting the search: the goal is unreachable.
    Exhausted,
}

/// The eight neighbours of a cell: the four edge-neighbours first.
const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::{CostmapParams, LETHAL};
    use crate::params::BaselineParams;
    use env::ScenarioSet;
    use env::footstep::Circle;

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
        let set = ScenarioSet::generate(200, 7, true);
        let mut planner = Planner::new();
        let (mut solved, mut unsolvable, mut cut_short) = (0, 0, 0);
        for preset in [BaselineParams::tuned(), BaselineParams::reference()] {
            for scenario in &set.scenarios {
                let goal = (scenario.goal.x, scenario.goal.y);
                let map = Costmap::build(
                    &preset.costmap,
                    (0.5 * goal.0, 0.5 * goal.1),
                    scenario.circles(),
                );
                for algorithm in ALL {
                    let params = PlannerParams {
                        algorithm,
                        ..preset.planner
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
                        assert_eq!(cells, expected, "{algorithm:?} {scenario:?} from {start:?}");
                        if cells.is_some() {
                            assert_eq!(planner.expanded, expanded, "{algorithm:?} {scenario:?}");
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
}
