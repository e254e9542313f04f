//! Orthogonal weight initialisation, as stable-baselines3 does it, from our own generator.
//!
//! burn's initialisers draw from a process-global generator, which concurrent trainings (or
//! tests) would share; drawing here keeps every run reproducible on its own.

use rand::RngExt;
use rand_distr::StandardNormal;

/// A `rows × cols` matrix (row-major) whose rows (if rows ≤ cols) or columns are orthonormal,
/// scaled by `gain`: Gram–Schmidt on a Gaussian matrix, like `torch.nn.init.orthogonal_`.
pub fn orthogonal(rows: usize, cols: usize, gain: f64, rng: &mut impl rand::Rng) -> Vec<f32> {
    // Orthonormalise the shorter side: vectors of length `len`, `count` of them.
    let (count, len) = if rows <= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    let mut vectors: Vec<Vec<f64>> = Vec::with_capacity(count);
    while vectors.len() < count {
        let mut v: Vec<f64> = (0..len).map(|_| rng.sample(StandardNormal)).collect();
        for u in &vectors {
            let dot: f64 = v.iter().zip(u).map(|(a, b)| a * b).sum();
            v.iter_mut().zip(u).for_each(|(a, b)| *a -= dot * b);
        }
        let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if norm > 1e-6 {
            v.iter_mut().for_each(|a| *a /= norm);
            vectors.push(v);
        }
    }
    let mut out = vec![0.0f32; rows * cols];
    for (i, v) in vectors.iter().enumerate() {
        for (j, x) in v.iter().enumerate() {
            let (r, c) = if rows <= cols { (i, j) } else { (j, i) };
            out[r * cols + c] = (gain * x) as f32;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn rows_or_columns_are_orthonormal_times_the_gain() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
        for (rows, cols) in [(3, 7), (7, 3), (5, 5)] {
            let m = orthogonal(rows, cols, 2.0, &mut rng);
            let (count, len) = if rows <= cols {
                (rows, cols)
            } else {
                (cols, rows)
            };
            let at = |i: usize, k: usize| {
                let idx = if rows <= cols {
                    i * cols + k
                } else {
                    k * cols + i
                };
                f64::from(m[idx])
            };
            for i in 0..count {
                for j in 0..count {
                    let dot: f64 = (0..len).map(|k| at(i, k) * at(j, k)).sum();
                    let want = if i == j { 4.0 } else { 0.0 };
                    assert!(
                        (dot - want).abs() < 1e-5,
                        "{rows}x{cols}: <{i},{j}> = {dot}"
                    );
                }
            }
        }
    }
}
