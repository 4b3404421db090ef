//! Localization on a saved map: AMCL (ROS amcl's algorithms) with a likelihood-field
//! beam model, KLD-sampling and random-particle recovery.

pub mod amcl;
pub mod kld;
pub mod likelihood_field;
pub mod motion;

pub use amcl::{overlap_ratio, Amcl, AmclConfig, Particle, PoseEstimate, UpdateOutcome};
pub use likelihood_field::{BeamModel, LikelihoodField};
pub use motion::OdomStep;
