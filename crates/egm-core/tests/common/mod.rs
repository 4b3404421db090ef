//! The synthetic drive's fixtures shared by the SLAM tests: stamping a pose list, and
//! running either back end over a drive (odometry, scans, laser at base_link).
#![allow(dead_code)]

use egm_core::graph::{GraphConfig, GraphSlam};
use egm_core::io::tum::StampedPose;
use egm_core::slam::{Slam, SlamConfig};
use egm_core::{LaserScan, Pose2};

/// Poses stamped 0.1 s apart (the synthetic drive's scan period).
pub fn stamped(poses: &[Pose2]) -> Vec<StampedPose> {
    poses
        .iter()
        .enumerate()
        .map(|(i, &pose)| StampedPose {
            stamp: i as f64 * 0.1,
            pose,
        })
        .collect()
}

/// The particle filter after every (odometry, scan) pair.
pub fn run_rbpf(cfg: SlamConfig, odom: &[Pose2], scans: &[LaserScan]) -> Slam {
    let mut slam = Slam::new(cfg).expect("config");
    for (o, s) in odom.iter().zip(scans) {
        slam.process(*o, s, &Pose2::IDENTITY).expect("process");
    }
    slam
}

/// The graph back end after every (odometry, scan) pair, finished (final optimisation).
pub fn run_graph(cfg: GraphConfig, odom: &[Pose2], scans: &[LaserScan]) -> GraphSlam {
    let mut g = GraphSlam::new(cfg).expect("config");
    for (o, s) in odom.iter().zip(scans) {
        g.process(*o, s, &Pose2::IDENTITY).expect("process");
    }
    g.finish().expect("finish");
    g
}
