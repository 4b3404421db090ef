//! Multi-sensor fusion (issue 3, paper §3.1): point cloud → scan projection (PC2LS),
//! per-sensor filter chains, and the fault-tolerant 360° merger.
//!
//! ```text
//! cloud (sensor frame) ──CloudProjector──► LaserScan in base_link ─┐
//! LiDAR LaserScan (sensor frame) ──────────────────────────────────┤ FilterChain per sensor
//!                                                                  ▼
//!                    ScanMerger: health check → base_link → motion-compensate → union
//!                                                                  ▼
//!                                    one 360° LaserScan + MergeStatus per sensor
//! ```
//! Typical use: register each sensor once with [`ScanMerger::add_sensor`], hand in data
//! as it arrives ([`ScanMerger::add_scan`], [`ScanMerger::add_cloud`]), and call
//! [`ScanMerger::merge`] at the output rate with an [`Odometry`] source. A mission's named
//! views (the 360° scan, the cameras' band, the low band, the full-view fans) come from
//! [`FusionViews`], which projects each cloud once per band.

mod bins;
pub mod filters;
mod merger;
mod odometry;
mod projection;
mod status;
mod views;

pub use bins::{fast_atan2, AngleBins};
pub use filters::{FilterChain, FilterConfig, ScanFilter};
pub use merger::{MergerConfig, ScanHeader, ScanMerger, SensorConfig, SensorKind};
pub use odometry::{delta_between, NoMotion, Odometry, OdometryBuffer};
pub use projection::{
    project_cloud, CloudProjector, CloudScalar, ProjectionConfig, ProjectionStats,
};
pub use status::{GarbageReason, InputVerdict, MergeStatus, SensorState, SensorStatus};
pub use views::{FusedViews, FusionViews, FusionViewsConfig};
