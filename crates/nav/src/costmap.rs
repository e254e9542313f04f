//! The costmap (thesis §4.1): a grid with an obstacle layer and an inflation layer, as nav2's
//! `obstacle_layer` + `inflation_layer` configured by the Bit-Bots (NOTES-bitbots §c).
//!
//! Cell costs follow nav2's convention: [`LETHAL`] where an obstacle covers the cell centre,
//! [`INSCRIBED`] where the robot's centre would put its footprint (a circle of `robot_radius`)
//! into an obstacle, then `252 · exp(−cost_scaling_factor · (d − robot_radius))` out to
//! `inflation_radius`, and [`FREE`] beyond. `d` is the exact distance from the cell centre to
//! the nearest obstacle surface: the obstacles are circles, so no distance transform is needed.

use crate::Circle;
use serde::{Deserialize, Serialize};

/// Cost of a cell far from every obstacle.
pub const FREE: u8 = 0;
/// The highest cost of a cell the robot's centre may occupy (nav2's 252).
pub const MAX_NON_OBSTACLE: u8 = 252;
/// Cost of a cell where the robot's footprint would overlap an obstacle (nav2's 253).
pub const INSCRIBED: u8 = 253;
/// Cost of a cell inside an obstacle (nav2's 254).
pub const LETHAL: u8 = 254;

/// Parameters of the costmap's grid and inflation layer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostmapParams {
    /// Side of a cell [m].
    pub resolution: f64,
    /// Extent along x [m].
    pub width: f64,
    /// Extent along y [m].
    pub height: f64,
    /// Radius of the robot's circular footprint [m]: cells closer than this to an obstacle
    /// are [`INSCRIBED`].
    pub robot_radius: f64,
    /// Distance from an obstacle beyond which a cell costs nothing [m].
    pub inflation_radius: f64,
    /// Exponential decay rate of the inflation cost [1/m].
    pub cost_scaling_factor: f64,
}

impl CostmapParams {
    /// The Bit-Bots' 2022 global costmap (`nav2_params.yaml`): 11 × 8 m at 0.05 m,
    /// robot radius 0.22 m, inflation radius 0.55 m, scaling factor 3.
    pub const REFERENCE: CostmapParams = CostmapParams {
        resolution: 0.05,
        width: 11.0,
        height: 8.0,
        robot_radius: 0.22,
        inflation_radius: 0.55,
        cost_scaling_factor: 3.0,
    };

    /// The costmap of the baseline as tuned with `cli tune-baseline` (the baseline's `tuned`
    /// preset): 7 × 7 m at 0.05 m, robot radius 0.134 m, inflation radius 0.672 m, scaling
    /// factor 17.9.
    pub const TUNED: CostmapParams = CostmapParams {
        resolution: 0.05,
        width: 7.0,
        height: 7.0,
        robot_radius: 0.134,
        inflation_radius: 0.672,
        cost_scaling_factor: 17.9,
    };
}

/// The inflation cost of a cell whose centre is `distance` from the nearest obstacle surface.
pub fn inflation_cost(params: &CostmapParams, distance: f64) -> u8 {
    if distance <= 0.0 {
        LETHAL
    } else if distance <= params.robot_radius {
        INSCRIBED
    } else if distance <= params.inflation_radius {
        let decay = (-params.cost_scaling_factor * (distance - params.robot_radius)).exp();
        (f64::from(MAX_NON_OBSTACLE) * decay) as u8
    } else {
        FREE
    }
}

/// A cell index (column, row).
pub type Cell = (usize, usize);

/// A grid of cell costs over a rectangle of the ground plane.
#[derive(Clone, Debug, PartialEq)]
pub struct Costmap {
    origin: (f64, f64),
    resolution: f64,
    nx: usize,
    ny: usize,
    costs: Vec<u8>,
}

impl Costmap {
    /// An obstacle-free map of `params`' size centred on `centre`.
    pub fn empty(params: &CostmapParams, centre: (f64, f64)) -> Costmap {
        let nx = ((params.width / params.resolution).round() as usize).max(1);
        let ny = ((params.height / params.resolution).round() as usize).max(1);
        let origin = (
            centre.0 - 0.5 * nx as f64 * params.resolution,
            centre.1 - 0.5 * ny as f64 * params.resolution,
        );
        Costmap {
            origin,
            resolution: params.resolution,
            nx,
            ny,
            costs: vec![FREE; nx * ny],
        }
    }

    /// The map of `params`' size centred on `centre` with `obstacles` marked and inflated.
    pub fn build<'a>(
        params: &CostmapParams,
        centre: (f64, f64),
        obstacles: impl IntoIterator<Item = &'a Circle>,
    ) -> Costmap {
        let mut map = Costmap::empty(params, centre);
        for circle in obstacles {
            map.add(params, circle);
        }
        map
    }

    /// Marks `circle` and its inflation, keeping the higher cost where layers overlap.
    fn add(&mut self, params: &CostmapParams, circle: &Circle) {
        let reach = circle.radius + params.inflation_radius;
        let (Some(cols), Some(rows)) = (
            self.span(circle.x - reach, circle.x + reach, self.origin.0, self.nx),
            self.span(circle.y - reach, circle.y + reach, self.origin.1, self.ny),
        ) else {
            return;
        };
        for row in rows.0..=rows.1 {
            for col in cols.0..=cols.1 {
                let (x, y) = self.cell_centre((col, row));
                let cost = inflation_cost(params, circle.surface_distance(x, y));
                let slot = &mut self.costs[row * self.nx + col];
                *slot = (*slot).max(cost);
            }
        }
    }

    /// The cell indices `[first, last]` along one axis that the interval `[lo, hi]` covers,
    /// or `None` if it misses the grid (or is not finite).
    fn span(&self, lo: f64, hi: f64, origin: f64, n: usize) -> Option<(usize, usize)> {
        let first = ((lo - origin) / self.resolution).floor();
        let last = ((hi - origin) / self.resolution).floor();
        if !(first.is_finite() && last.is_finite()) || last < 0.0 || first >= n as f64 {
            return None;
        }
        let clamp = |f: f64| f.clamp(0.0, (n - 1) as f64) as usize;
        Some((clamp(first), clamp(last)))
    }

    /// Number of columns and rows.
    pub fn size(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Side of a cell [m].
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// World position of the lower-left corner of cell (0, 0).
    pub fn origin(&self) -> (f64, f64) {
        self.origin
    }

    /// The cell containing the world point (x, y), if it lies on the map.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<Cell> {
        let fx = ((x - self.origin.0) / self.resolution).floor();
        let fy = ((y - self.origin.1) / self.resolution).floor();
        (fx >= 0.0 && fy >= 0.0 && fx < self.nx as f64 && fy < self.ny as f64)
            .then_some((fx as usize, fy as usize))
    }

    /// The world position of a cell's centre.
    pub fn cell_centre(&self, cell: Cell) -> (f64, f64) {
        (
            self.origin.0 + (cell.0 as f64 + 0.5) * self.resolution,
            self.origin.1 + (cell.1 as f64 + 0.5) * self.resolution,
        )
    }

    /// The cost of a cell (which must lie on the map).
    pub fn cost(&self, cell: Cell) -> u8 {
        self.costs[cell.1 * self.nx + cell.0]
    }

    /// The cost at a world point, [`LETHAL`] off the map.
    pub fn cost_at(&self, x: f64, y: f64) -> u8 {
        self.cell_of(x, y).map_or(LETHAL, |c| self.cost(c))
    }

    /// Whether the robot's centre may be in this cell: not inside the inscribed radius.
    pub fn is_free(&self, cell: Cell) -> bool {
        self.cost(cell) < INSCRIBED
    }

    /// All costs, row by row from the bottom (row 0 at the lowest y).
    pub fn costs(&self) -> &[u8] {
        &self.costs
    }

    /// Sets one cell's cost (for hand-made maps).
    pub fn set_cost(&mut self, cell: Cell, cost: u8) {
        self.costs[cell.1 * self.nx + cell.0] = cost;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> CostmapParams {
        CostmapParams::REFERENCE
    }

    #[test]
    fn inflation_decays_exponentially_from_the_inscribed_radius() {
        let p = params();
        assert_eq!(inflation_cost(&p, -0.01), LETHAL);
        assert_eq!(inflation_cost(&p, 0.1), INSCRIBED);
        assert_eq!(inflation_cost(&p, 0.22), INSCRIBED);
        // Just beyond the footprint: nav2's 252 · exp(−3 · (d − 0.22)).
        assert_eq!(inflation_cost(&p, 0.2201), 251);
        let at = |d: f64| (252.0 * (-3.0f64 * (d - 0.22)).exp()) as u8;
        assert_eq!(inflation_cost(&p, 0.3), at(0.3));
        assert_eq!(at(0.3), 198);
        assert_eq!(inflation_cost(&p, 0.55), at(0.55));
        assert_eq!(at(0.55), 93);
        assert_eq!(inflation_cost(&p, 0.5501), FREE);
        // Monotone non-increasing with distance.
        let costs: Vec<u8> = (0..120)
            .map(|i| inflation_cost(&p, i as f64 * 0.005))
            .collect();
        assert!(costs.windows(2).all(|w| w[0] >= w[1]));
    }

    #[test]
    fn obstacle_cells_are_lethal_and_surrounded_by_inflation() {
        let p = params();
        let c = Circle {
            x: 1.0,
            y: 0.5,
            radius: 0.2,
        };
        let map = Costmap::build(&p, (0.0, 0.0), [&c]);
        assert_eq!(map.size(), (220, 160));
        assert_eq!(map.cost_at(1.0, 0.5), LETHAL);
        assert_eq!(map.cost_at(1.0 + 0.18, 0.5), LETHAL);
        // 0.2 + 0.22 = 0.42 from the centre: the edge of the inscribed ring.
        assert_eq!(map.cost_at(1.0 + 0.38, 0.5), INSCRIBED);
        let cell = map.cell_of(1.0 + 0.6, 0.5).unwrap();
        let (x, y) = map.cell_centre(cell);
        assert_eq!(map.cost(cell), inflation_cost(&p, c.surface_distance(x, y)));
        assert!(map.cost(cell) > FREE && map.cost(cell) < INSCRIBED);
        assert_eq!(map.cost_at(1.0 + 0.8, 0.5), FREE);
        assert_eq!(map.cost_at(-2.0, -1.0), FREE);
        // Off the map everything is lethal.
        assert_eq!(map.cost_at(6.0, 0.0), LETHAL);
        assert_eq!(map.cell_of(-5.51, 0.0), None);
    }

    #[test]
    fn overlapping_obstacles_keep_the_higher_cost_and_obstacles_off_the_map_are_ignored() {
        let p = params();
        let a = Circle {
            x: 0.0,
            y: 0.0,
            radius: 0.2,
        };
        let b = Circle {
            x: 0.6,
            y: 0.0,
            radius: 0.2,
        };
        let far = Circle {
            x: 40.0,
            y: 0.0,
            radius: 0.3,
        };
        let map = Costmap::build(&p, (0.0, 0.0), [&a, &b, &far]);
        let single = Costmap::build(&p, (0.0, 0.0), [&a]);
        for (i, (&both, &one)) in map.costs().iter().zip(single.costs()).enumerate() {
            assert!(both >= one, "cell {i}");
        }
        assert_eq!(map.cost_at(0.3, 0.0), INSCRIBED);
        assert_eq!(map.cost_at(5.4, 0.0), FREE);
    }
}
