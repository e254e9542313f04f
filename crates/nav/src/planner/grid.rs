//! The grid as one search sees it: the map's costs, the planner's weights and the goal, with
//! the costs of steps and of straight segments between cell centres (their supercover walk).

use super::PlannerParams;
use crate::costmap::{Cell, Costmap, INSCRIBED, MAX_NON_OBSTACLE};

/// `f64::hypot(dx, dy)` for every offset (dx, dy) between two cells of a map up to the size
/// seen, so that a search's distances are look-ups with the very values `hypot` gives.
#[derive(Debug, Default)]
pub(super) struct Lengths {
    width: usize,
    height: usize,
    table: Vec<f64>,
}

impl Lengths {
    /// Makes the table cover a map of `nx` × `ny` cells.
    pub(super) fn cover(&mut self, nx: usize, ny: usize) {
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
    pub(super) fn between(&self, a: Cell, b: Cell) -> f64 {
        self.table[a.1.abs_diff(b.1) * self.width + a.0.abs_diff(b.0)]
    }
}
/// The view of one search: the map's costs, weights and the goal cell.
pub(super) struct Search<'a> {
    lengths: &'a Lengths,
    costs: &'a [u8],
    nx: usize,
    ny: usize,
    resolution: f64,
    pub(super) params: &'a PlannerParams,
    pub(super) goal: Cell,
    /// The length of the step to each of the [`NEIGHBOURS`] [m].
    step_length: [f64; 8],
}

impl<'a> Search<'a> {
    pub(super) fn new(
        map: &'a Costmap,
        lengths: &'a Lengths,
        params: &'a PlannerParams,
        goal: Cell,
    ) -> Self {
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

    pub(super) fn cell(&self, index: u32) -> Cell {
        (index as usize % self.nx, index as usize / self.nx)
    }

    pub(super) fn index(&self, cell: Cell) -> u32 {
        (cell.1 * self.nx + cell.0) as u32
    }

    pub(super) fn is_free(&self, index: usize) -> bool {
        self.costs[index] < INSCRIBED
    }

    /// The neighbour of `cell` in direction `k` of [`NEIGHBOURS`], if it lies on the map.
    pub(super) fn neighbour(&self, cell: Cell, k: usize) -> Option<Cell> {
        let (dx, dy) = NEIGHBOURS[k];
        // Below 0 wraps round to a huge index, off the map like one past the last.
        let x = cell.0.wrapping_add_signed(dx as isize);
        let y = cell.1.wrapping_add_signed(dy as isize);
        (x < self.nx && y < self.ny).then_some((x, y))
    }

    pub(super) fn distance(&self, a: Cell, b: Cell) -> f64 {
        self.lengths.between(a, b) * self.resolution
    }

    pub(super) fn heuristic(&self, c: Cell) -> f64 {
        self.params.w_heuristic_cost * self.params.w_euc_cost * self.distance(c, self.goal)
    }

    /// The cost of a segment of `length` whose cells' costs add up to `sum` over `count` cells.
    pub(super) fn cost(&self, length: f64, sum: u32, count: u32) -> f64 {
        let mean = f64::from(sum) / (f64::from(count) * f64::from(MAX_NON_OBSTACLE));
        length * (self.params.w_euc_cost + self.params.w_traversal_cost * mean)
    }

    /// The cost of the straight segment a → b between cell centres, or `None` if it touches a
    /// cell that is not free. The cells touched are its supercover: every cell the line passes
    /// through, and both cells beside a grid corner it passes exactly through. The walk steps
    /// on cell indices and sums the costs as integers (exactly the floating-point sum).
    pub(super) fn segment_cost(&self, a: Cell, b: Cell) -> Option<f64> {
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
    pub(super) fn step_cost(&self, cell: Cell, k: usize) -> Option<f64> {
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
    pub(super) fn step_clear(&self, cell: Cell, k: usize) -> bool {
        let (dx, dy) = NEIGHBOURS[k];
        let i = cell.1 * self.nx + cell.0;
        dx == 0
            || dy == 0
            || (self.is_free(i.wrapping_add_signed(dx as isize))
                && self.is_free(i.wrapping_add_signed(dy as isize * self.nx as isize)))
    }

    /// An optimistic segment cost from the end cells only (Lazy Theta*'s guess, checked later).
    pub(super) fn guessed_cost(&self, a: Cell, b: Cell) -> f64 {
        let ends =
            u32::from(self.costs[a.1 * self.nx + a.0]) + u32::from(self.costs[b.1 * self.nx + b.0]);
        self.cost(self.distance(a, b), ends, 2)
    }
}

/// The eight neighbours of a cell: the four edge-neighbours first.
pub(super) const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];
