//! Exact Euclidean distance transform of a grid (Felzenszwalb & Huttenlocher, 2012):
//! two passes of the 1D lower-envelope-of-parabolas transform, O(cells).
//! The likelihood field of AMCL and the inflation layer of the costmap both sit on it.

/// Squared distance standing in for "no seed in this row/column" (finite so that the
/// parabola intersections never compute inf − inf).
const FAR: f64 = 1e15;

/// Reusable buffers for [`DistanceTransform::squared`]; one per map, kept across calls.
#[derive(Debug, Clone, Default)]
pub struct DistanceTransform {
    f: Vec<f64>,
    d: Vec<f64>,
    v: Vec<usize>,
    z: Vec<f64>,
    cols: Vec<f64>,
}

impl DistanceTransform {
    pub fn new() -> Self {
        Self::default()
    }

    /// Squared distance (in cells, between cell centres) from every cell of a
    /// `width × height` row-major grid to the nearest cell where `seed[i]` is true.
    /// Cells farther than any seed (no seed at all) get a value ≥ 1e15.
    /// `out` is resized to `width * height`.
    pub fn squared(&mut self, width: usize, height: usize, seed: &[bool], out: &mut Vec<f32>) {
        let n = width * height;
        debug_assert_eq!(seed.len(), n);
        out.clear();
        out.resize(n, 0.0);
        let m = width.max(height);
        self.f.resize(m, 0.0);
        self.d.resize(m, 0.0);
        self.v.resize(m, 0);
        self.z.resize(m + 1, 0.0);
        self.cols.clear();
        self.cols.resize(n, 0.0);
        // Pass 1: along each column (over rows).
        for col in 0..width {
            for row in 0..height {
                self.f[row] = if seed[row * width + col] { 0.0 } else { FAR };
            }
            dt1d(
                &self.f[..height],
                &mut self.d[..height],
                &mut self.v,
                &mut self.z,
            );
            for row in 0..height {
                self.cols[row * width + col] = self.d[row];
            }
        }
        // Pass 2: along each row, on the column result.
        for row in 0..height {
            let base = row * width;
            self.f[..width].copy_from_slice(&self.cols[base..base + width]);
            dt1d(
                &self.f[..width],
                &mut self.d[..width],
                &mut self.v,
                &mut self.z,
            );
            for col in 0..width {
                out[base + col] = self.d[col] as f32;
            }
        }
    }
}

/// 1D squared distance transform of the sampled function `f` into `d`.
fn dt1d(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        let qf = q as f64;
        // Pop parabolas hidden by the new one; z[0] = -inf stops the loop at k = 0.
        let mut s;
        loop {
            let p = v[k] as f64;
            s = ((f[q] + qf * qf) - (f[v[k]] + p * p)) / (2.0 * qf - 2.0 * p);
            if s <= z[k] {
                k -= 1;
            } else {
                break;
            }
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        let qf = q as f64;
        while z[k + 1] < qf {
            k += 1;
        }
        let p = v[k] as f64;
        *dq = (qf - p) * (qf - p) + f[v[k]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(width: usize, height: usize, seed: &[bool]) -> Vec<f32> {
        let mut out = vec![f32::INFINITY; width * height];
        for r in 0..height {
            for c in 0..width {
                for r2 in 0..height {
                    for c2 in 0..width {
                        if seed[r2 * width + c2] {
                            let d =
                                ((r as f32 - r2 as f32).powi(2)) + (c as f32 - c2 as f32).powi(2);
                            let o = &mut out[r * width + c];
                            *o = o.min(d);
                        }
                    }
                }
            }
        }
        out
    }

    #[test]
    fn matches_brute_force_on_scattered_seeds() {
        let (w, h) = (23, 17);
        let seed: Vec<bool> = (0..w * h)
            .map(|i| (i * 7919) % 53 == 0 || i == 100)
            .collect();
        let mut dt = DistanceTransform::new();
        let mut out = Vec::new();
        dt.squared(w, h, &seed, &mut out);
        let b = brute(w, h, &seed);
        for i in 0..w * h {
            assert!(
                (out[i] - b[i]).abs() < 1e-3,
                "cell {i}: {} vs {}",
                out[i],
                b[i]
            );
        }
    }

    #[test]
    fn no_seed_gives_far_values() {
        let mut dt = DistanceTransform::new();
        let mut out = Vec::new();
        dt.squared(4, 3, &[false; 12], &mut out);
        assert!(out.iter().all(|&d| d >= 1e14));
    }
}
