//! An angular bucket index of the footprints around one sensor origin.
//!
//! Every ray of a sensor frame starts at the same 2D point, so instead of a spatial tree we
//! bin the footprints by the bearing interval they cover as seen from there, each bin sorted
//! by a lower bound of the distance. A ray then tests only its bin's footprints, nearest
//! first, and stops as soon as the next lower bound is beyond its best hit. Rebuilt per
//! frame (a few hundred footprints) and reused, so no allocation once warm.

use crate::footprint::Geom;
use egm_core::geometry::normalize_angle;
use std::f64::consts::PI;

pub struct PolarIndex {
    amin: f64,
    amax: f64,
    inv_bw: f64,
    bins: Vec<Vec<(f64, u32)>>,
}

impl PolarIndex {
    /// Bins covering bearings [amin, amax] (relative to the sensor heading, within [-π, π]).
    pub fn new(amin: f64, amax: f64, nbins: usize) -> PolarIndex {
        let nbins = nbins.max(1);
        let span = (amax - amin).max(1e-9);
        PolarIndex {
            amin,
            amax,
            inv_bw: nbins as f64 / span,
            bins: vec![Vec::new(); nbins],
        }
    }

    /// Fills the bins with the active footprints that `keep` accepts and that may lie within
    /// `max_range` of `(ox, oy)`; bearings are relative to `yaw`.
    pub fn build(
        &mut self,
        ox: f64,
        oy: f64,
        yaw: f64,
        geoms: &[Geom],
        max_range: f64,
        keep: impl Fn(&Geom) -> bool,
    ) {
        for b in &mut self.bins {
            b.clear();
        }
        for (i, g) in geoms.iter().enumerate() {
            if !g.active || !keep(g) {
                continue;
            }
            let (dx, dy) = (g.cx - ox, g.cy - oy);
            let d = dx.hypot(dy);
            let near = d - g.r;
            if near > max_range {
                continue;
            }
            if d <= g.r * 1.000_001 + 1e-9 {
                self.insert(self.amin, self.amax, 0.0, i as u32);
                continue;
            }
            let phi = normalize_angle(dy.atan2(dx) - yaw);
            let hw = (g.r / d).asin() + 1e-9;
            let (lo, hi) = (phi - hw, phi + hw);
            self.insert(lo, hi, near, i as u32);
            if lo < -PI {
                self.insert(lo + 2.0 * PI, PI, near, i as u32);
            }
            if hi > PI {
                self.insert(-PI, hi - 2.0 * PI, near, i as u32);
            }
        }
        for b in &mut self.bins {
            if b.len() > 1 {
                b.sort_unstable_by(|a, c| a.0.total_cmp(&c.0));
            }
        }
    }

    fn insert(&mut self, lo: f64, hi: f64, near: f64, idx: u32) {
        let lo = lo.max(self.amin);
        let hi = hi.min(self.amax);
        if lo > hi {
            return;
        }
        let last = self.bins.len() - 1;
        let k0 = (((lo - self.amin) * self.inv_bw) as usize).min(last);
        let k1 = (((hi - self.amin) * self.inv_bw) as usize).min(last);
        for b in &mut self.bins[k0..=k1] {
            b.push((near, idx));
        }
    }

    /// The candidates for a ray at relative bearing `rel` (clamped into the index span).
    #[inline]
    pub fn bin(&self, rel: f64) -> &[(f64, u32)] {
        let k = ((rel - self.amin) * self.inv_bw).max(0.0) as usize;
        &self.bins[k.min(self.bins.len() - 1)]
    }
}
