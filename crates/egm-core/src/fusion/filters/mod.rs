//! Per-sensor scan filters, chained. Each filter is one small type that edits a scan in
//! place and says how it treats the REP 117 special values: `+inf` (no return within
//! range), `-inf` (closer than `range_min`), NaN (invalid reading). A "hit" is a finite
//! reading inside `[range_min, range_max)` ([`LaserScan::is_hit`]); the smoothing filters
//! only ever read and write hits, so they never turn "nothing there" into a point.

mod median;
mod non_finite;
mod range_clip;
mod spatial_average;
mod speckle;
mod temporal_average;

pub use median::{MedianConfig, MedianFilter};
pub use non_finite::{NonFiniteConfig, Replacement};
pub use range_clip::RangeClipConfig;
pub use spatial_average::{SpatialAverageConfig, SpatialMovingAverage};
pub use speckle::{SpeckleConfig, SpeckleFilter};
pub use temporal_average::{TemporalAverageConfig, TemporalMovingAverage};

use crate::error::{EgmError, Result};
use crate::scan::{is_return, LaserScan};
use serde::{Deserialize, Serialize};

/// One step of a per-sensor chain. `Send` so a merger can be moved to a worker thread
/// (and run with the Python GIL released).
pub trait ScanFilter: Send {
    /// Short name for logs and status.
    fn name(&self) -> &'static str;
    /// Edits `scan` in place.
    fn apply(&mut self, scan: &mut LaserScan);
    /// Forgets any history (temporal filters); the default has none.
    fn reset(&mut self) {}
}

/// A filter described as data (for config files and Python dicts): `{"type": "median",
/// "half_window": 2}`. Build it with [`FilterConfig::build`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum FilterConfig {
    RangeClip(RangeClipConfig),
    NonFinite(NonFiniteConfig),
    SpatialAverage(SpatialAverageConfig),
    TemporalAverage(TemporalAverageConfig),
    Median(MedianConfig),
    Speckle(SpeckleConfig),
}

impl FilterConfig {
    /// Validates and builds the filter.
    pub fn build(&self) -> Result<Box<dyn ScanFilter>> {
        Ok(match self {
            FilterConfig::RangeClip(c) => Box::new(c.validated()?),
            FilterConfig::NonFinite(c) => Box::new(*c),
            FilterConfig::SpatialAverage(c) => Box::new(SpatialMovingAverage::new(*c)?),
            FilterConfig::TemporalAverage(c) => Box::new(TemporalMovingAverage::new(*c)?),
            FilterConfig::Median(c) => Box::new(MedianFilter::new(*c)?),
            FilterConfig::Speckle(c) => Box::new(SpeckleFilter::new(*c)?),
        })
    }

    /// Parses a JSON list of filter objects, e.g. from a config file or Python.
    pub fn list_from_json(json: &str) -> Result<Vec<FilterConfig>> {
        serde_json::from_str(json).map_err(|e| EgmError::invalid("filters", json, e.to_string()))
    }
}

/// The filters of one sensor, applied in order.
#[derive(Default)]
pub struct FilterChain {
    filters: Vec<Box<dyn ScanFilter>>,
}

impl FilterChain {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn from_configs(configs: &[FilterConfig]) -> Result<Self> {
        let filters = configs
            .iter()
            .map(|c| c.build())
            .collect::<Result<Vec<_>>>()?;
        Ok(FilterChain { filters })
    }

    pub fn push(&mut self, f: Box<dyn ScanFilter>) {
        self.filters.push(f);
    }

    pub fn len(&self) -> usize {
        self.filters.len()
    }

    pub fn is_empty(&self) -> bool {
        self.filters.is_empty()
    }

    pub fn names(&self) -> Vec<&'static str> {
        self.filters.iter().map(|f| f.name()).collect()
    }

    pub fn reset(&mut self) {
        self.filters.iter_mut().for_each(|f| f.reset());
    }
}

impl ScanFilter for FilterChain {
    fn name(&self) -> &'static str {
        "chain"
    }
    fn apply(&mut self, scan: &mut LaserScan) {
        for f in &mut self.filters {
            f.apply(scan);
        }
    }
    fn reset(&mut self) {
        FilterChain::reset(self)
    }
}

impl std::fmt::Debug for FilterChain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}

/// The jump test shared by the smoothing filters: may `other` be averaged with `centre`?
/// Within `max(jump_abs, jump_rel · centre)` metres of it (a depth edge is a larger step).
#[inline]
/// Copies the scan's ranges into `input` (so a filter reads the unfiltered values while it
/// writes the scan) and yields, for every beam that is a hit, its index, its range, the
/// index where its ±`k` window starts, and that window of the unfiltered ranges.
pub(crate) fn hit_windows<'a>(
    scan: &LaserScan,
    input: &'a mut Vec<f32>,
    k: usize,
) -> impl Iterator<Item = (usize, f32, usize, &'a [f32])> + 'a {
    input.clear();
    input.extend_from_slice(&scan.ranges);
    let input: &'a [f32] = input;
    let (lo, hi) = (scan.range_min, scan.range_max);
    let n = input.len();
    (0..n).filter_map(move |i| {
        let c = input[i];
        is_return(c, lo, hi).then(|| {
            let from = i.saturating_sub(k);
            (i, c, from, &input[from..(i + k + 1).min(n)])
        })
    })
}

pub(crate) fn same_surface(centre: f32, other: f32, jump_abs: f32, jump_rel: f32) -> bool {
    (other - centre).abs() <= jump_abs.max(jump_rel * centre)
}

pub(crate) fn check_jump(abs: f32, rel: f32, filter: &str) -> Result<()> {
    if !(abs.is_finite() && abs >= 0.0) {
        return Err(EgmError::invalid(
            format!("{filter}.jump_threshold"),
            abs,
            "must be finite and ≥ 0",
        ));
    }
    if !(rel.is_finite() && rel >= 0.0) {
        return Err(EgmError::invalid(
            format!("{filter}.jump_relative"),
            rel,
            "must be finite and ≥ 0",
        ));
    }
    Ok(())
}

#[cfg(test)]
pub(crate) fn scan_of(ranges: &[f32]) -> LaserScan {
    LaserScan {
        stamp: 0.0,
        angle_min: -1.0,
        angle_increment: 0.01,
        range_min: 0.1,
        range_max: 20.0,
        ranges: ranges.to_vec(),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may panic
mod tests {
    use super::*;

    #[test]
    fn configs_parse_from_json_and_build() {
        let fs = FilterConfig::list_from_json(
            r#"[{"type": "range_clip", "lower": 0.2},
                {"type": "spatial_average", "half_window": 2},
                {"type": "temporal_average", "window": 3},
                {"type": "median"}, {"type": "speckle"}, {"type": "non_finite"}]"#,
        )
        .unwrap();
        assert_eq!(fs.len(), 6);
        let chain = FilterChain::from_configs(&fs).unwrap();
        assert_eq!(
            chain.names(),
            [
                "range_clip",
                "spatial_average",
                "temporal_average",
                "median",
                "speckle",
                "non_finite"
            ]
        );
    }

    #[test]
    fn unknown_filter_or_field_is_an_error() {
        assert!(FilterConfig::list_from_json(r#"[{"type": "blur"}]"#).is_err());
        let e = FilterConfig::list_from_json(r#"[{"type": "median", "halfwindow": 2}]"#);
        assert!(e.is_err());
        let bad = FilterConfig::Median(MedianConfig { half_window: 0 });
        assert!(bad.build().is_err());
    }
}
