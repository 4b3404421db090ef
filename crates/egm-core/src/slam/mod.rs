//! Rao-Blackwellized particle filter SLAM (GMapping) and its enhanced variant (EGM):
//! motion model → scan-matching proposal → log-domain weights → N_eff (eq. 9) →
//! resampling when the policy says so → normalisation (eq. 10) → jitter of low-weight
//! particles → map update.

mod config;
pub mod loop_search;
mod motion;
mod plausibility;
mod rbpf;
mod resampling;
mod trajectory;

pub use config::{
    InitialSpread, JitterConfig, LoopSearchConfig, ResamplingConfig, ResamplingPolicy,
    RescueConfig, SlamConfig, MAX_USABLE_RANGE, MIN_RESOLUTION,
};
pub use motion::MotionModel;
pub use plausibility::{
    Admission, InputReport, Jump, OdometryBounds, OdometryGate, OnImplausible, SkippedScan,
};
pub use rbpf::{LoopClosure, Particle, Slam, UpdateStats};
pub use resampling::{effective_sample_size, normalize_log_weights, resample, ResamplingScheme};
