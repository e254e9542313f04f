//! Several parameters: the exact terms of the continuous and categorical parameters (cheap)
//! plus an upper bound for the stepped ones (whose exact terms need error functions) rule out
//! most kernels; only the rest get exact terms, a grid cell's per kind of kernel once.

use super::cell::{Cell, Masses, cell_bound, threshold};
use super::{Density, Scratch, Terms, log_sum_exp, max};

impl Density {
    /// The cells of each stepped parameter's points: per parameter (`None` for others), the
    /// distinct cells and each point's index among them.
    pub(super) fn cells(&self, points: &[Vec<f64>]) -> Vec<Option<(Vec<Cell>, Vec<usize>)>> {
        self.params
            .iter()
            .enumerate()
            .map(|(p, terms)| {
                let Terms::Stepped {
                    log, step, kinds, ..
                } = terms
                else {
                    return None;
                };
                let mut cells: Vec<Cell> = Vec::new();
                let index = points
                    .iter()
                    .map(|x| match cells.iter().position(|c| c.value == x[p]) {
                        Some(j) => j,
                        None => {
                            cells.push(Cell::new(x[p], *log, *step, kinds.len()));
                            cells.len() - 1
                        }
                    })
                    .collect();
                Some((cells, index))
            })
            .collect()
    }

    /// The term of kernel k at point `x` (number i among the points of `cells`), parameter by
    /// parameter as the plain evaluation adds them.
    fn exact(
        &self,
        x: &[f64],
        i: usize,
        k: usize,
        cells: &mut [Option<(Vec<Cell>, Vec<usize>)>],
        masses: &mut Masses,
    ) -> f64 {
        let mut acc = self.log_weights[k];
        for (p, (terms, cell)) in self.params.iter().zip(cells.iter_mut()).enumerate() {
            acc += match terms {
                Terms::Continuous { log, mu, inv, c } => {
                    let t = if *log { x[p].ln() } else { x[p] };
                    let z = (t - mu[k]) * inv[k];
                    c[k] - 0.5 * z * z
                }
                Terms::Categorical { by_choice } => {
                    by_choice[(x[p] as usize).min(by_choice.len() - 1)][k]
                }
                Terms::Stepped { kinds, kind_of, .. } => {
                    let (cells, index) = cell.as_mut().expect("stepped parameters have cells");
                    cells[index[i]].term(kinds, kind_of[k], self.has_prior, masses)
                }
            };
        }
        acc
    }

    /// The log-density at point `x` (number i among the points of `cells`), any parameters.
    ///
    /// Per kernel, `row` gathers the exact continuous and categorical terms and, for stepped
    /// parameters, −ln mass (a cell's probability is at most 1): with no stepped parameter these
    /// are the terms. Otherwise the exact term of the kernel with the largest bound gives a
    /// [`threshold`]; kernels whose bound is below it, then those whose bound tightened by
    /// [`cell_bound`] is, are left out as the log-sum-exp would leave them; the rest get
    /// exact terms.
    pub(super) fn joint(
        &self,
        x: &[f64],
        i: usize,
        cells: &mut [Option<(Vec<Cell>, Vec<usize>)>],
        scratch: &mut Scratch,
    ) -> f64 {
        let row = &mut scratch.row;
        row.clear();
        row.extend_from_slice(&self.base_bound);
        let mut any_stepped = false;
        for (p, terms) in self.params.iter().enumerate() {
            match terms {
                Terms::Continuous { log, mu, inv, c } => {
                    let t = if *log { x[p].ln() } else { x[p] };
                    for (((a, &m), &v), &c) in row.iter_mut().zip(mu).zip(inv).zip(c) {
                        let z = (t - m) * v;
                        *a += c - 0.5 * z * z;
                    }
                }
                Terms::Categorical { by_choice } => {
                    let column = &by_choice[(x[p] as usize).min(by_choice.len() - 1)];
                    for (a, b) in row.iter_mut().zip(column) {
                        *a += b;
                    }
                }
                Terms::Stepped { .. } => any_stepped = true,
            }
        }
        if !any_stepped {
            return log_sum_exp(row);
        }
        let top = max(row);
        let best = row.iter().position(|&v| v == top).unwrap_or(0);
        let theta = threshold(self.exact(x, i, best, cells, &mut scratch.masses));
        let kept = &mut scratch.kept;
        kept.clear();
        kept.extend((0..row.len()).filter(|&k| row[k] >= theta));
        for (terms, cell) in self.params.iter().zip(cells.iter()) {
            let (
                Terms::Stepped {
                    mu, inv, ln_sigma, ..
                },
                Some((cells, index)),
            ) = (terms, cell)
            else {
                continue;
            };
            let cell = &cells[index[i]];
            for &k in kept.iter() {
                let (a, b) = ((cell.l - mu[k]) * inv[k], (cell.r - mu[k]) * inv[k]);
                row[k] += cell_bound(a, b, cell.ln_width - ln_sigma[k]);
            }
        }
        kept.retain(|&k| row[k] >= theta);
        let mut terms = std::mem::take(&mut scratch.terms);
        terms.clear();
        let masses = &mut scratch.masses;
        terms.extend(kept.iter().map(|&k| self.exact(x, i, k, cells, masses)));
        let d = log_sum_exp(&terms);
        scratch.terms = terms;
        d
    }
}
