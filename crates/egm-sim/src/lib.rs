//! egm-sim: the simulated world of the paper's experiments (§4.1, Figure 7).
//!
//! A scenario file ([`scenario`]) describes a room of objects made of parts, each a 2D
//! footprint ([`footprint`]) with a height band. [`world::World`] puts them into rapier2d
//! together with a Tiago-like robot ([`robot`]) whose wheel odometry drifts ([`odometry`]),
//! and runs the sensors of a named setup ([`setups`]): 2D LiDARs ([`lidar`]) and RGB-D
//! cameras ([`camera`]) that see exactly the parts whose bands their rays meet.
//! glam (rapier's math) stays inside [`world`]; the API speaks `egm_core::Pose2`/`Pose3`.

pub mod camera;
pub mod footprint;
pub mod lidar;
pub mod odometry;
pub mod polar_index;
pub mod raster;
pub mod render;
pub mod robot;
pub mod scenario;
pub mod setups;
pub mod world;

pub use camera::{CameraConfig, CameraReading};
pub use lidar::{LidarConfig, LidarReading};
pub use odometry::OdometryConfig;
pub use raster::RasterOptions;
pub use render::FootprintView;
pub use robot::RobotConfig;
pub use scenario::Scenario;
pub use setups::SensorSetup;
pub use world::{Contact, Reading, World, WorldConfig};
