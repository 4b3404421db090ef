//! Synthetic worlds for the navigation tests: occupancy maps of rooms with boxes, scans by
//! ray casting on them (plus round obstacles such as people), noisy odometry, and the
//! closed loop of a navigator driving a unicycle through them ([`NavLoop`]).
#![allow(dead_code)]

use egm_core::geometry::normalize_angle;
use egm_core::grid::OccupancyMap;
use egm_core::planning::{NavCommand, NavScans, NavStatus, Navigator, NavigatorConfig};
use egm_core::{LaserScan, Pose2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub const RES: f64 = 0.05;

/// A free `w × h` m room with 0.1 m walls, plus axis-aligned boxes (x0, y0, x1, y1) in m.
pub fn room(w: f64, h: f64, boxes: &[(f64, f64, f64, f64)]) -> OccupancyMap {
    let (nc, nr) = ((w / RES).round() as usize, (h / RES).round() as usize);
    let mut m = OccupancyMap::new(nc, nr, RES, Pose2::IDENTITY).expect("map");
    for r in 0..nr {
        for c in 0..nc {
            let (x, y) = m.cell_to_world(c, r);
            let wall = x < 0.1 || y < 0.1 || x > w - 0.1 || y > h - 0.1;
            let inbox = boxes
                .iter()
                .any(|&(x0, y0, x1, y1)| x >= x0 && x <= x1 && y >= y0 && y <= y1);
            m.data[r * nc + c] = if wall || inbox { 1.0 } else { 0.0 };
        }
    }
    m
}

/// A 10 × 8 m room with boxes placed without symmetry, so every place looks different.
pub fn distinctive_room() -> OccupancyMap {
    room(
        10.0,
        8.0,
        &[
            (2.0, 5.0, 3.0, 6.5),
            (6.0, 1.0, 6.6, 2.2),
            (7.5, 5.5, 9.0, 6.0),
            (4.5, 3.5, 5.0, 4.0),
            (0.1, 3.0, 1.0, 3.4),
        ],
    )
}

/// A round obstacle (a person's legs seen as one disc) for the scans.
#[derive(Clone, Copy, Debug)]
pub struct Disc {
    pub x: f64,
    pub y: f64,
    pub r: f64,
}

fn ray_disc(ox: f64, oy: f64, dx: f64, dy: f64, d: &Disc) -> Option<f64> {
    let (fx, fy) = (ox - d.x, oy - d.y);
    let b = fx * dx + fy * dy;
    let c = fx * fx + fy * fy - d.r * d.r;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then_some(t)
}

/// A 360° scan (`beams` beams from −π) from `sensor` (in map), by marching each ray in
/// quarter-cell steps until an occupied cell, or a disc; +inf beyond `range_max`.
pub fn cast_scan(
    map: &OccupancyMap,
    sensor: &Pose2,
    beams: usize,
    range_max: f64,
    discs: &[Disc],
    noise: f64,
    rng: &mut ChaCha8Rng,
) -> LaserScan {
    let inc = 2.0 * std::f64::consts::PI / beams as f64;
    let n = Normal::new(0.0, noise.max(1e-12)).expect("normal");
    let mut ranges = Vec::with_capacity(beams);
    for i in 0..beams {
        let a = sensor.theta - std::f64::consts::PI + inc * i as f64;
        let (dx, dy) = (a.cos(), a.sin());
        let mut hit = f64::INFINITY;
        let step = RES / 4.0;
        let mut t = 0.0;
        while t < range_max {
            let (x, y) = (sensor.x + t * dx, sensor.y + t * dy);
            match map.world_to_cell(x, y) {
                Some((c, r)) if map.get(c, r) >= 0.65 => {
                    hit = t;
                    break;
                }
                None => break,
                _ => {}
            }
            t += step;
        }
        for d in discs {
            if let Some(td) = ray_disc(sensor.x, sensor.y, dx, dy, d) {
                hit = hit.min(td);
            }
        }
        let r = if hit < range_max {
            (hit + n.sample(rng)).max(0.05)
        } else {
            f64::INFINITY
        };
        ranges.push(r as f32);
    }
    LaserScan {
        stamp: 0.0,
        angle_min: -std::f32::consts::PI,
        angle_increment: inc as f32,
        range_min: 0.05,
        range_max: range_max as f32,
        ranges,
    }
}

/// Scan endpoints in `map` (for the DWA's raw obstacle points).
pub fn scan_points(scan: &LaserScan, sensor: &Pose2) -> Vec<(f64, f64)> {
    (0..scan.len())
        .filter(|&i| scan.is_hit(scan.ranges[i]))
        .map(|i| {
            let a = sensor.theta + scan.angle(i) as f64;
            let r = scan.ranges[i] as f64;
            (sensor.x + r * a.cos(), sensor.y + r * a.sin())
        })
        .collect()
}

/// Wheel odometry that drifts: every true increment is scaled and rotated by noise.
pub struct Odometry {
    pub pose: Pose2,
    pub trans_noise: f64,
    pub rot_noise: f64,
}

impl Odometry {
    pub fn new(start: Pose2) -> Self {
        Odometry {
            pose: start,
            trans_noise: 0.05,
            rot_noise: 0.05,
        }
    }

    /// Feeds the true motion `from → to`; returns the odometry pose.
    pub fn step(&mut self, from: &Pose2, to: &Pose2, rng: &mut ChaCha8Rng) -> Pose2 {
        let d = to.relative_to(from);
        let trans = d.translation_norm();
        let noisy = Pose2::new(
            d.x * (1.0 + self.trans_noise * rng.gen_range(-1.0..1.0)),
            d.y * (1.0 + self.trans_noise * rng.gen_range(-1.0..1.0)),
            d.theta * (1.0 + self.rot_noise * rng.gen_range(-1.0..1.0))
                + 0.02 * trans * rng.gen_range(-1.0..1.0),
        );
        self.pose = self.pose.compose(&noisy);
        self.pose
    }
}

/// Moves `pose` toward `target` by at most `step` m (turning first when the heading is off).
pub fn drive_toward(pose: &Pose2, target: (f64, f64), step: f64) -> Pose2 {
    let want = (target.1 - pose.y).atan2(target.0 - pose.x);
    let err = normalize_angle(want - pose.theta);
    if err.abs() > 0.2 {
        return Pose2::new(
            pose.x,
            pose.y,
            normalize_angle(pose.theta + err.signum() * 0.15),
        );
    }
    let d = (target.0 - pose.x).hypot(target.1 - pose.y).min(step);
    let th = normalize_angle(pose.theta + err);
    Pose2::new(pose.x + d * th.cos(), pose.y + d * th.sin(), th)
}

pub fn dist(a: &Pose2, b: &Pose2) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

/// A unicycle that follows velocity commands within acceleration limits.
#[derive(Clone, Copy, Debug)]
pub struct Robot {
    pub pose: Pose2,
    pub v: f64,
    pub w: f64,
}

impl Robot {
    pub fn new(pose: Pose2) -> Self {
        Robot {
            pose,
            v: 0.0,
            w: 0.0,
        }
    }

    pub fn apply(&mut self, cmd_v: f64, cmd_w: f64, dt: f64, acc_v: f64, acc_w: f64) {
        self.v += (cmd_v - self.v).clamp(-acc_v * dt, acc_v * dt);
        self.w += (cmd_w - self.w).clamp(-acc_w * dt, acc_w * dt);
        let th = self.pose.theta + 0.5 * self.w * dt;
        self.pose.x += self.v * dt * th.cos();
        self.pose.y += self.v * dt * th.sin();
        self.pose.theta = normalize_angle(self.pose.theta + self.w * dt);
    }
}

/// Distance from `p` to the nearest occupied cell centre of `map` (brute force, for checks).
pub fn clearance(map: &OccupancyMap, p: &Pose2) -> f64 {
    let mut best = f64::INFINITY;
    for r in 0..map.height {
        for c in 0..map.width {
            if map.get(c, r) >= 0.65 {
                let (x, y) = map.cell_to_world(c, r);
                best = best.min((x - p.x).hypot(y - p.y));
            }
        }
    }
    best
}

/// The control period of the closed-loop tests (s).
pub const PERIOD: f64 = 0.05;

/// A mission's control loop in miniature: a [`Navigator`] on `map`, the unicycle it drives
/// within the DWA's acceleration limits, and ray-cast scans of the map plus people.
pub struct NavLoop {
    pub map: OccupancyMap,
    pub nav: Navigator,
    pub robot: Robot,
    pub rng: ChaCha8Rng,
    pub t: f64,
    /// The status of every period so far.
    pub statuses: Vec<NavStatus>,
}

impl NavLoop {
    /// Scan noise from `seed`; set the goal on `nav`.
    pub fn new(map: OccupancyMap, start: Pose2, cfg: NavigatorConfig, seed: u64) -> Self {
        let nav = Navigator::new(&map, cfg).expect("navigator");
        NavLoop {
            map,
            nav,
            robot: Robot::new(start),
            rng: ChaCha8Rng::seed_from_u64(seed),
            t: 0.0,
            statuses: Vec::new(),
        }
    }

    /// One period with the people `discs` (a 360-beam, 8 m scan); the navigator's command.
    pub fn step(&mut self, discs: &[Disc]) -> NavCommand {
        let scan = cast_scan(
            &self.map,
            &self.robot.pose,
            360,
            8.0,
            discs,
            0.005,
            &mut self.rng,
        );
        self.step_scan(&scan)
    }

    /// One period on a given scan.
    pub fn step_scan(&mut self, scan: &LaserScan) -> NavCommand {
        let cmd = self
            .nav
            .step(
                &self.robot.pose,
                Some(&self.robot.pose),
                (self.robot.v, self.robot.w),
                &NavScans::main(scan),
                self.t,
            )
            .expect("step");
        let c = &self.nav.config().dwa;
        self.robot
            .apply(cmd.v, cmd.w, PERIOD, c.acc_lim_x, c.acc_lim_theta);
        self.t += PERIOD;
        self.statuses.push(cmd.status);
        cmd
    }

    /// The robot's distance to the edge of a person.
    pub fn gap(&self, d: &Disc) -> f64 {
        dist(&self.robot.pose, &Pose2::new(d.x, d.y, 0.0)) - d.r
    }

    pub fn replans(&self) -> usize {
        self.nav.stats().replans
    }
}
