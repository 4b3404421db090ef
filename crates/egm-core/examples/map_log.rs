//! Maps a CARMEN log and scores it: the whole-log benchmark without Python.
//!
//! `cargo run --release --example map_log -- LOG [RELATIONS] [--preset egm] [--particles N]
//!  [--seed S] [--set JSON] [--fov DEG]
//!  [--time-offset S] [--out DIR]` prints wall time, real-time factor, peak memory
//! and, with RELATIONS, the relations metric; `--out` writes trajectory.tum, map.yaml/pgm/png
//! and stats.json (the filter's per-update statistics).

use egm_core::eval::relations_error;
use egm_core::io::{carmen, map_files, relations, tum};
use egm_core::slam::{Slam, SlamConfig};
use std::path::PathBuf;

fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .map(|l| l.to_string())
        })
        .and_then(|l| {
            l.split_whitespace()
                .nth(1)
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut pos = Vec::new();
    let (mut preset, mut particles, mut seed, mut set, mut out) =
        ("egm".to_string(), None, 0u64, None, None);
    let mut options = carmen::CarmenOptions::default();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--preset" => preset = args.next().ok_or("--preset needs a value")?,
            "--particles" => {
                particles = Some(
                    args.next()
                        .ok_or("--particles needs a value")?
                        .parse::<usize>()?,
                )
            }
            "--seed" => seed = args.next().ok_or("--seed needs a value")?.parse()?,
            "--set" => set = Some(args.next().ok_or("--set needs JSON")?),
            "--fov" => {
                let deg: f64 = args.next().ok_or("--fov needs degrees")?.parse()?;
                options.flaser_fov = deg.to_radians();
            }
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
        .ok_or("usage: map_log LOG [RELATIONS] [options]")?;
    let mut cfg = SlamConfig::preset(&preset)?;
    if let Some(json) = set {
        cfg = egm_core::overlay::overlay_json(&cfg, &json)?;
    }
    if let Some(n) = particles {
        cfg.particles = n;
    }
    cfg.seed = seed;
    let t0 = std::time::Instant::now();
    let log = carmen::read_carmen(log_path, &options)?;
    if log.odometry_check.repaired {
        eprintln!("odometry: {}", log.odometry_check);
    } else if log.held_odometry.moving_scans > 0 {
        eprintln!("odometry: {}", log.held_odometry);
    }
    if let Some(t) = &log.time_offset {
        eprintln!("odometry: {t}");
    }
    let t_read = t0.elapsed().as_secs_f64();
    let mut slam = Slam::new(cfg)?;
    for rec in &log.lasers {
        slam.process(rec.odom, &rec.scan, &rec.laser_mount)?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let span = log.lasers.last().map_or(0.0, |l| l.scan.stamp) - log.lasers[0].scan.stamp;
    let stats = slam.stats();
    let resamples = stats.iter().filter(|s| s.resampled).count();
    let evals = stats.iter().map(|s| s.mean_evaluations).sum::<f64>() / stats.len() as f64;
    println!("mean evaluations per match {evals:.1}");
    println!(
        "scans {} updates {} resamples {} | read {:.1}s total {:.1}s | real-time x{:.0} | peak {:.0} MiB | tiles {:?}",
        slam.scans_processed(),
        stats.len(),
        resamples,
        t_read,
        wall,
        span.abs() / wall,
        peak_rss_mib(),
        slam.map_memory()
    );
    let traj = slam.trajectory();
    if let Some(dir) = &out {
        std::fs::create_dir_all(dir)?;
        tum::write_tum(&dir.join("trajectory.tum"), &traj)?;
        let map = slam.map();
        map_files::write_map(&map, &dir.join("map.yaml"))?;
        map_files::write_png(&map, &dir.join("map.png"))?;
        std::fs::write(dir.join("stats.json"), serde_json::to_string(stats)?)?;
    }
    if let Some(rel) = pos.get(1) {
        let rels = relations::read_relations(rel)?;
        // Both trajectories of the one run: the matches between updates are output only.
        for (what, t) in [
            ("", traj.clone()),
            (" (odometry between updates)", slam.trajectory_with(false)),
        ] {
            let r = relations_error(&t, &rels)?;
            println!(
                "relations{what} {} matched {} missed | trans {:.4} ± {:.4} m | rot {:.3} ± {:.3} deg",
                r.matched, r.missed, r.trans.mean, r.trans.std, r.rot_deg.mean, r.rot_deg.std
            );
        }
    }
    Ok(())
}
