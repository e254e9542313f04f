//! The search itself: A*, Theta* and Lazy Theta* on the open list, with the flood from the goal
//! that finds out early when there is no path, over the [`Planner`]'s reusable buffers.

use super::grid::{NEIGHBOURS, Search};
use super::{Algorithm, Planner, PlannerParams};
use crate::costmap::{Cell, Costmap};
use std::cmp::Ordering;

/// An entry of the open list: ordered so that the heap pops the smallest `f`, ties broken by the
/// larger `g` (deeper first), then by the index, so the search is deterministic. The order is
/// on integers, which the heap compares faster than floats: `f` and `g` are sums of
/// non-negative terms, and the bits of non-negative floats order as the floats do (`+ 0.0`
/// turns a −0 from a zero heuristic weight into +0, which `total_cmp` would put below it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Key {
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
/// One cell's search state (24 bytes, so that the states of a search's neighbourhood stay in
/// cache); valid only where its mark is the current search's.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct NodeState {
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

impl Planner {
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
    pub(super) fn search(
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
