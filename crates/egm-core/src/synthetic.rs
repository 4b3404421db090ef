//! A small synthetic world with known truth: a room with square pillars, a drive around
//! it with drifting odometry, and an ideal 180-beam laser with ±1 cm noise. Used by tests,
//! benchmarks and the built-in demo, so that they need no data from elsewhere.

use crate::geometry::{normalize_angle, Pose2};
use crate::scan::LaserScan;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A wall segment ((x1, y1), (x2, y2)).
pub type Segment = ((f64, f64), (f64, f64));

/// A recorded drive: true poses, odometry poses and one scan per pose (10 Hz stamps).
pub struct Drive {
    pub truth: Vec<Pose2>,
    pub odom: Vec<Pose2>,
    pub scans: Vec<LaserScan>,
}

/// The room: 12 m × 8 m with four square pillars.
pub fn world() -> Vec<Segment> {
    let mut w = vec![
        ((-1.0, -1.0), (11.0, -1.0)),
        ((11.0, -1.0), (11.0, 7.0)),
        ((11.0, 7.0), (-1.0, 7.0)),
        ((-1.0, 7.0), (-1.0, -1.0)),
    ];
    // Square pillars make the room non-symmetric.
    for &(cx, cy, h) in &[
        (3.0, 3.0, 0.4),
        (7.5, 2.5, 0.6),
        (5.0, 5.5, 0.3),
        (9.0, 5.0, 0.25),
    ] {
        let c = [
            (cx - h, cy - h),
            (cx + h, cy - h),
            (cx + h, cy + h),
            (cx - h, cy + h),
        ];
        for i in 0..4 {
            w.push((c[i], c[(i + 1) % 4]));
        }
    }
    w
}

/// Range along bearing `a` (robot frame) from pose `p`, or `max`.
pub fn cast(world: &[Segment], p: &Pose2, a: f64, max: f64) -> f64 {
    let (dx, dy) = (p.theta + a).sin_cos();
    let (dx, dy) = (dy, dx);
    let mut best = max;
    for &((x1, y1), (x2, y2)) in world {
        let (ex, ey) = (x2 - x1, y2 - y1);
        let den = dx * ey - dy * ex;
        if den.abs() < 1e-12 {
            continue;
        }
        let t = ((x1 - p.x) * ey - (y1 - p.y) * ex) / den;
        let u = ((x1 - p.x) * dy - (y1 - p.y) * dx) / den;
        if t > 0.0 && (0.0..=1.0).contains(&u) {
            best = best.min(t);
        }
    }
    best
}

/// Two laps around the room with seeded odometry drift and range noise.
pub fn drive(seed: u64) -> Drive {
    let w = world();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let corners: [(f64, f64); 5] = [(0.5, 0.5), (9.5, 0.5), (9.5, 6.0), (1.5, 6.0), (0.5, 0.5)];
    let mut truth = vec![Pose2::new(0.5, 0.5, 0.0)];
    for _lap in 0..2 {
        for c in corners.windows(2) {
            let (a, b) = (c[0], c[1]);
            let heading = (b.1 - a.1).atan2(b.0 - a.0);
            // Turn in place, then drive in 5 cm steps.
            let mut last = *truth.last().expect("start");
            while normalize_angle(heading - last.theta).abs() > 0.05 {
                let d = normalize_angle(heading - last.theta).clamp(-0.1, 0.1);
                last = Pose2::new(last.x, last.y, last.theta + d);
                truth.push(last);
            }
            let steps = ((b.0 - a.0).hypot(b.1 - a.1) / 0.05) as usize;
            for k in 1..=steps {
                let f = k as f64 / steps as f64;
                truth.push(Pose2::new(
                    a.0 + f * (b.0 - a.0),
                    a.1 + f * (b.1 - a.1),
                    heading,
                ));
            }
        }
    }
    // Odometry: each true step with 5 % translation noise and a small heading bias.
    let mut odom = vec![truth[0]];
    for t in truth.windows(2) {
        let d = t[1].relative_to(&t[0]);
        let noisy = Pose2::new(
            d.x * (1.0 + 0.05 * rng.gen_range(-1.0..1.0)),
            d.y,
            d.theta * 1.03 + 0.002 * d.x.abs().max(0.01) * rng.gen_range(-1.0..1.0) + 0.0015 * d.x,
        );
        let last = *odom.last().expect("odom");
        odom.push(last.compose(&noisy));
    }
    let scans = truth
        .iter()
        .enumerate()
        .map(|(i, p)| laser_scan(&w, p, i as f64 * 0.1, &mut rng))
        .collect();
    Drive { truth, odom, scans }
}

/// The ideal laser of [`drive`] at `pose`: 180 beams over 180° (centred, 1° apart), 20 m,
/// ±1 cm uniform noise drawn from `rng` beam by beam.
pub fn laser_scan(world: &[Segment], pose: &Pose2, stamp: f64, rng: &mut impl Rng) -> LaserScan {
    let n = 180;
    let inc = std::f64::consts::PI / n as f64;
    LaserScan {
        stamp,
        angle_min: (-std::f64::consts::FRAC_PI_2 + 0.5 * inc) as f32,
        angle_increment: inc as f32,
        range_min: 0.0,
        range_max: 20.0,
        ranges: (0..n)
            .map(|k| {
                let a = -std::f64::consts::FRAC_PI_2 + (k as f64 + 0.5) * inc;
                (cast(world, pose, a, 20.0) + 0.01 * rng.gen_range(-1.0..1.0)) as f32
            })
            .collect(),
    }
}
