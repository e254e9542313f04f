//! The search as first written, straightforward and slow: every segment's cost from its
//! supercover through [`Costmap::cost`], distances from `f64::hypot`, fresh buffers per search
//! and no unsolvability check, so an unsolvable query expands the start's whole region. The
//! tests hold the fast search in `planner.rs` to exactly this one's paths and expansion counts.

use super::grid::NEIGHBOURS;
use super::{Algorithm, PlannerParams};
use crate::costmap::{Cell, Costmap, MAX_NON_OBSTACLE};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The cells of the cheapest path from `from` to `goal` (both free), or `None`, and the number
/// of nodes expanded.
pub(super) fn search(
    map: &Costmap,
    params: &PlannerParams,
    from: Cell,
    goal: Cell,
) -> (Option<Vec<Cell>>, usize) {
    let (nx, ny) = map.size();
    let index = |c: Cell| c.1 * nx + c.0;
    let cell = |i: usize| (i % nx, i / nx);
    let distance = |a: Cell, b: Cell| {
        let (dx, dy) = (a.0 as f64 - b.0 as f64, a.1 as f64 - b.1 as f64);
        dx.hypot(dy) * map.resolution()
    };
    let heuristic = |c: Cell| params.w_heuristic_cost * params.w_euc_cost * distance(c, goal);
    let segment_cost = |a: Cell, b: Cell| {
        let (mut sum, mut count) = (0.0, 0usize);
        let clear = supercover(a, b, |c| {
            sum += f64::from(map.cost(c));
            count += 1;
            map.is_free(c)
        });
        clear.then(|| {
            let mean = sum / (count as f64 * f64::from(MAX_NON_OBSTACLE));
            distance(a, b) * (params.w_euc_cost + params.w_traversal_cost * mean)
        })
    };
    let guessed_cost = |a: Cell, b: Cell| {
        let mean =
            (f64::from(map.cost(a)) + f64::from(map.cost(b))) / (2.0 * f64::from(MAX_NON_OBSTACLE));
        distance(a, b) * (params.w_euc_cost + params.w_traversal_cost * mean)
    };
    let neighbours = |c: Cell| {
        NEIGHBOURS.into_iter().filter_map(move |(dx, dy)| {
            let (x, y) = (c.0 as i64 + dx, c.1 as i64 + dy);
            (x >= 0 && y >= 0 && x < nx as i64 && y < ny as i64).then_some((x as usize, y as usize))
        })
    };

    let mut g = vec![f64::INFINITY; nx * ny];
    let mut parent: Vec<usize> = (0..nx * ny).collect();
    let mut closed = vec![false; nx * ny];
    let mut open = BinaryHeap::new();
    let mut expanded = 0;
    g[index(from)] = 0.0;
    open.push(Open {
        f: heuristic(from),
        g: 0.0,
        index: index(from) as u32,
    });
    while let Some(Open {
        g: g_popped,
        index: i,
        ..
    }) = open.pop()
    {
        let i = i as usize;
        if closed[i] || g_popped > g[i] {
            continue;
        }
        let c = cell(i);
        if params.algorithm == Algorithm::LazyThetaStar && parent[i] != i {
            // Lazy Theta*: check the assumed parent's line of sight now.
            let p = parent[i];
            if let Some(cost) = segment_cost(cell(p), c) {
                g[i] = g[p] + cost;
            } else {
                let mut best: Option<(usize, f64)> = None;
                for n in neighbours(c) {
                    let j = index(n);
                    if closed[j]
                        && let Some(cost) = segment_cost(n, c)
                        && best.is_none_or(|(_, b)| g[j] + cost < b)
                    {
                        best = Some((j, g[j] + cost));
                    }
                }
                let (p, cost) = best.expect("opened from an expanded neighbour");
                parent[i] = p;
                g[i] = cost;
            }
        }
        closed[i] = true;
        expanded += 1;
        if c == goal {
            let mut cells = vec![c];
            let mut k = i;
            while parent[k] != k {
                k = parent[k];
                cells.push(cell(k));
            }
            cells.reverse();
            return (Some(cells), expanded);
        }
        for next in neighbours(c) {
            let j = index(next);
            if closed[j] || !map.is_free(next) {
                continue;
            }
            let through_node = segment_cost(c, next).map(|cost| (i, g[i] + cost));
            let p = parent[i];
            let relaxed = match params.algorithm {
                Algorithm::AStar => through_node,
                Algorithm::ThetaStar => match segment_cost(cell(p), next) {
                    Some(cost) if p != i => Some((p, g[p] + cost)),
                    _ => through_node,
                },
                Algorithm::LazyThetaStar => through_node.map(|direct| {
                    if p == i {
                        direct
                    } else {
                        (p, g[p] + guessed_cost(cell(p), next))
                    }
                }),
            };
            if let Some((p, g_next)) = relaxed
                && g_next < g[j]
            {
                g[j] = g_next;
                parent[j] = p;
                open.push(Open {
                    f: g_next + heuristic(next),
                    g: g_next,
                    index: j as u32,
                });
            }
        }
    }
    (None, expanded)
}

/// Visits the cells the straight line between two cell centres touches, corners included
/// (both side cells when it passes exactly through a grid corner). Stops early and returns
/// `false` as soon as `visit` does.
fn supercover(a: Cell, b: Cell, mut visit: impl FnMut(Cell) -> bool) -> bool {
    let (mut x, mut y) = (a.0 as i64, a.1 as i64);
    let (dx, dy) = (b.0 as i64 - x, b.1 as i64 - y);
    let (sx, sy) = (dx.signum(), dy.signum());
    let (nx, ny) = (dx.abs(), dy.abs());
    let cell = |x: i64, y: i64| (x as usize, y as usize);
    if !visit(cell(x, y)) {
        return false;
    }
    let (mut ix, mut iy) = (0, 0);
    while ix < nx || iy < ny {
        let decision = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx;
        if decision == 0 {
            if !visit(cell(x + sx, y)) || !visit(cell(x, y + sy)) {
                return false;
            }
            x += sx;
            y += sy;
            ix += 1;
            iy += 1;
        } else if decision < 0 {
            x += sx;
            ix += 1;
        } else {
            y += sy;
            iy += 1;
        }
        if !visit(cell(x, y)) {
            return false;
        }
    }
    true
}

/// An entry of the open list: the heap pops the smallest `f`, ties broken by the larger `g`,
/// then by the smaller index (floats compared with `total_cmp`).
#[derive(Clone, Copy, Debug)]
struct Open {
    f: f64,
    g: f64,
    index: u32,
}

impl PartialEq for Open {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Open {}
impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then(self.g.total_cmp(&other.g))
            .then(other.index.cmp(&self.index))
    }
}
