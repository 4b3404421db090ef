//! Maps a CARMEN log with the graph back end and scores it, without Python.
//!
//! `cargo run --release --example map_log_graph -- LOG [RELATIONS] [--set JSON] [--time-offset S] [--out DIR]`
//! prints wall time, real-time factor, the graph's statistics and, with RELATIONS, the
//! relations metric.

use egm_core::eval::relations_error;
use egm_core::graph::{GraphConfig, GraphSlam};
use egm_core::io::{carmen, map_files, relations, tum};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut pos = Vec::new();
    let (mut set, mut out) = (None, None);
    let mut options = carmen::CarmenOptions::default();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--set" => set = Some(args.next().ok_or("--set needs JSON")?),
            "--time-offset" => {
                options.laser_time_offset =
                    Some(args.next().ok_or("--time-offset needs seconds")?.parse()?)
            }
            "--out" => out = Some(PathBuf::from(args.next().ok_or("--out needs a dir")?)),
            _ => pos.push(PathBuf::from(a)),
        }
    }
    let log_path = pos
        .first()
        .ok_or("usage: map_log_graph LOG [RELATIONS] [options]")?;
    let mut cfg = GraphConfig::preset("graph")?;
    if let Some(json) = set {
        cfg = egm_core::overlay::overlay_json(&cfg, &json)?;
        cfg.validate()?;
    }
    let log = carmen::read_carmen(log_path, &options)?;
    if log.odometry_check.repaired {
        eprintln!("odometry: {}", log.odometry_check);
    } else if log.held_odometry.moving_scans > 0 {
        eprintln!("odometry: {}", log.held_odometry);
    }
    if let Some(t) = &log.time_offset {
        eprintln!("odometry: {t}");
    }
    let t0 = std::time::Instant::now();
    let mut slam = GraphSlam::new(cfg)?;
    for rec in &log.lasers {
        slam.process(rec.odom, &rec.scan, &rec.laser_mount)?;
    }
    slam.finish()?;
    let wall = t0.elapsed().as_secs_f64();
    let span = log.lasers.last().map_or(0.0, |l| l.scan.stamp) - log.lasers[0].scan.stamp;
    println!("{}", serde_json::to_string(&slam.stats())?);
    println!(
        "scans {} | slam {:.1}s | real-time x{:.0}",
        slam.scans_processed(),
        wall,
        span.abs() / wall
    );
    let traj = slam.trajectory();
    if let Some(dir) = &out {
        std::fs::create_dir_all(dir)?;
        tum::write_tum(&dir.join("trajectory.tum"), &traj)?;
        let map = slam.map();
        map_files::write_map(&map, &dir.join("map.yaml"))?;
        map_files::write_png(&map, &dir.join("map.png"))?;
    }
    if let Some(rel) = pos.get(1) {
        let rels = relations::read_relations(rel)?;
        let r = relations_error(&traj, &rels)?;
        println!(
            "relations {} matched {} missed | trans {:.4} ± {:.4} m | rot {:.3} ± {:.3} deg",
            r.matched, r.missed, r.trans.mean, r.trans.std, r.rot_deg.mean, r.rot_deg.std
        );
    }
    Ok(())
}
