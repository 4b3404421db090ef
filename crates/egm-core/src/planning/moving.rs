//! What moves near the robot: the scan's small segments tracked from period to period in
//! the odometry frame, and where they are going.
//!
//! DWA checks its trajectories against this period's scan as if the world stood still. A
//! person walking across the robot's way at 1 m/s is a metre from where the scan saw them
//! by the time the robot gets there, and a camera that sees only the near edge of their
//! torso (the rest in a gap between the cameras' views) sees them late. So each period the
//! scan is cut into segments (consecutive returns closer than `segment_gap`); the small
//! ones (a torso, a pair of legs: at most `max_size` across) are matched to the tracks of
//! the periods before by nearest centroid; a track seen `min_age` times that moves faster
//! than `min_speed` is moving, and DWA checks each simulated pose against its points moved
//! along its velocity to that pose's time (up to `horizon` ahead): the robot does not drive
//! where a walker is about to be, and may pass where they were. In `odom` the world's static part stands still (the odometry
//! drifts millimetres over a second), so what moves there moves.
//!
//! A segment cut by an edge of the scan's view (a neighbouring beam with no camera on it,
//! or a nearer return hiding its end) may grow or shrink from one period to the next, and
//! its centroid with it: such a change of extent by more than `gate` resets the track's
//! velocity rather than read it as motion.

use super::dwa::MovingObstacle;
use crate::check;
use crate::error::Result;
use crate::geometry::Pose2;
use crate::scan::LaserScan;
use serde::{Deserialize, Serialize};

/// The moving-obstacle tracker's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MovingConfig {
    /// How far ahead (s) DWA trusts a moving segment's velocity (beyond, it is taken to
    /// stand where it got to). `None` = off (the default; docs/concepts.md has what it was
    /// measured to do).
    pub horizon: Option<f64>,
    /// Only returns this near (m, from base_link) are tracked (3.0, DWA's scan range).
    pub range: f64,
    /// Consecutive returns closer than this (m) belong to one segment (0.15).
    pub segment_gap: f64,
    /// Segments wider than this (m, their extent) are not tracked (0.8): walls, tables.
    pub max_size: f64,
    /// Segments with fewer returns are not tracked (3).
    pub min_points: usize,
    /// A segment continues a track when its centroid lies within this (m) of the track's
    /// predicted one (0.3).
    pub gate: f64,
    /// Matches before a track's velocity is used (3).
    pub min_age: usize,
    /// Slower tracks (m/s) stand still (0.3): centroid jitter of a standing thing.
    pub min_speed: f64,
    /// Faster tracks (m/s) are mismatches (2.5): no one walks that fast indoors.
    pub max_speed: f64,
    /// Weight of the newest velocity measurement (0.5).
    pub smoothing: f64,
    /// A track not matched for this long (s) is dropped (0.3).
    pub lost_after: f64,
}

impl Default for MovingConfig {
    fn default() -> Self {
        MovingConfig {
            horizon: None,
            range: 3.0,
            segment_gap: 0.15,
            max_size: 0.8,
            min_points: 3,
            gate: 0.3,
            min_age: 3,
            min_speed: 0.3,
            max_speed: 2.5,
            smoothing: 0.5,
            lost_after: 0.3,
        }
    }
}

impl MovingConfig {
    pub fn validate(&self) -> Result<()> {
        if let Some(h) = self.horizon {
            check::non_negative("moving.horizon", h)?;
        }
        for (name, v) in [
            ("moving.range", self.range),
            ("moving.segment_gap", self.segment_gap),
            ("moving.max_size", self.max_size),
            ("moving.gate", self.gate),
            ("moving.max_speed", self.max_speed),
            ("moving.lost_after", self.lost_after),
        ] {
            check::positive(name, v)?;
        }
        check::non_negative("moving.min_speed", self.min_speed)?;
        check::positive("moving.smoothing", self.smoothing)?;
        check::unit("moving.smoothing", self.smoothing)?;
        Ok(())
    }
}

/// One segment of a scan, in odom.
#[derive(Debug, Clone)]
struct Segment {
    centroid: (f64, f64),
    extent: f64,
    points: Vec<(f64, f64)>,
}

/// A tracked segment (odom).
#[derive(Debug, Clone)]
pub struct Track {
    pub centroid: (f64, f64),
    /// m/s, odom.
    pub velocity: (f64, f64),
    /// Matches so far (1 when new).
    pub age: usize,
    extent: f64,
    seen_at: f64,
    points: Vec<(f64, f64)>,
}

impl Track {
    pub fn speed(&self) -> f64 {
        self.velocity.0.hypot(self.velocity.1)
    }
}

/// The tracker (see the module's description).
#[derive(Debug, Clone)]
pub struct MovingTracker {
    config: MovingConfig,
    tracks: Vec<Track>,
    last_stamp: Option<f64>,
}

impl MovingTracker {
    pub fn new(config: MovingConfig) -> Result<Self> {
        config.validate()?;
        Ok(MovingTracker {
            config,
            tracks: Vec::new(),
            last_stamp: None,
        })
    }

    pub fn config(&self) -> &MovingConfig {
        &self.config
    }

    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    pub fn clear(&mut self) {
        self.tracks.clear();
        self.last_stamp = None;
    }

    /// The tracks that move (seen `min_age` times, between `min_speed` and `max_speed`).
    pub fn moving(&self) -> impl Iterator<Item = &Track> {
        let c = &self.config;
        self.tracks
            .iter()
            .filter(move |t| t.age >= c.min_age && (c.min_speed..=c.max_speed).contains(&t.speed()))
    }

    /// One period: `scan` (base_link) taken at `odom` (base_link in odom). A scan whose
    /// stamp is not newer than the last one's is the same view again and is skipped.
    pub fn update(&mut self, odom: &Pose2, scan: &LaserScan) {
        if self.config.horizon.is_none() {
            self.tracks.clear();
            return;
        }
        let now = scan.stamp;
        if self.last_stamp.is_some_and(|t| now <= t) {
            return;
        }
        self.last_stamp = Some(now);
        let c = self.config.clone();
        let segments = self.segments(odom, scan);
        let mut taken = vec![false; segments.len()];
        // Greedy nearest match of every track to a segment, oldest tracks first.
        self.tracks.sort_by_key(|t| std::cmp::Reverse(t.age));
        for track in &mut self.tracks {
            let dt = now - track.seen_at;
            let (px, py) = (
                track.centroid.0 + track.velocity.0 * dt,
                track.centroid.1 + track.velocity.1 * dt,
            );
            let best = segments
                .iter()
                .enumerate()
                .filter(|(i, _)| !taken[*i])
                .map(|(i, s)| (i, (s.centroid.0 - px).hypot(s.centroid.1 - py)))
                .filter(|&(_, d)| d <= c.gate)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let Some((i, _)) = best else { continue };
            taken[i] = true;
            let s = &segments[i];
            let measured = (
                (s.centroid.0 - track.centroid.0) / dt,
                (s.centroid.1 - track.centroid.1) / dt,
            );
            if (s.extent - track.extent).abs() > c.gate {
                // Cut by the view's edge: the centroid moved with the extent.
                track.velocity = (0.0, 0.0);
                track.age = 1;
            } else if track.age == 1 {
                track.velocity = measured;
                track.age = 2;
            } else {
                let a = c.smoothing;
                track.velocity = (
                    track.velocity.0 + a * (measured.0 - track.velocity.0),
                    track.velocity.1 + a * (measured.1 - track.velocity.1),
                );
                track.age += 1;
            }
            track.centroid = s.centroid;
            track.extent = s.extent;
            track.points.clone_from(&s.points);
            track.seen_at = now;
        }
        self.tracks.retain(|t| now - t.seen_at <= c.lost_after);
        for (s, taken) in segments.into_iter().zip(taken) {
            if !taken {
                self.tracks.push(Track {
                    centroid: s.centroid,
                    velocity: (0.0, 0.0),
                    age: 1,
                    extent: s.extent,
                    seen_at: now,
                    points: s.points,
                });
            }
        }
    }

    /// The moving tracks as DWA's moving obstacles, in the frame of `pose` = base_link in
    /// map, given `odom` = base_link in odom at the same instant; appended to `out`.
    pub fn obstacles_in(&self, pose: &Pose2, odom: &Pose2, out: &mut Vec<MovingObstacle>) {
        let Some(horizon) = self.config.horizon else {
            return;
        };
        let to_map = pose.compose(&odom.inverse());
        let (s, c) = to_map.theta.sin_cos();
        for t in self.moving() {
            let (vx, vy) = t.velocity;
            out.push(MovingObstacle {
                points: t
                    .points
                    .iter()
                    .map(|&(x, y)| to_map.transform_point(x, y))
                    .collect(),
                velocity: (c * vx - s * vy, s * vx + c * vy),
                until: horizon,
            });
        }
    }

    /// The scan's trackable segments in odom: runs of consecutive returns within `range`,
    /// each closer than `segment_gap` to the one before (a beam or two with no reading
    /// between them bridged), at most `max_size` across, with at least `min_points` returns,
    /// and seen whole: the beams just past both ends read farther or nothing within range.
    /// A run whose end is hidden by a nearer return, or lies in a part of the view no camera
    /// covers (NaN), may be any part of something larger.
    fn segments(&self, odom: &Pose2, scan: &LaserScan) -> Vec<Segment> {
        /// NaN beams bridged inside a segment (a pixel's lost depth, not a gap in the view).
        const BRIDGED: usize = 2;
        let c = &self.config;
        let mut out = Vec::new();
        let mut run = Run::default();
        let mut push = |run: &mut Run, end_whole: bool| {
            if run.whole_start && end_whole && run.points.len() >= c.min_points.max(1) {
                let pts = &run.points;
                let (first, last) = (pts[0], pts[pts.len() - 1]);
                let extent = pts
                    .iter()
                    .map(|p| (p.0 - first.0).hypot(p.1 - first.1))
                    .fold((last.0 - first.0).hypot(last.1 - first.1), f64::max);
                if extent <= c.max_size {
                    let n = pts.len() as f64;
                    let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
                    out.push(Segment {
                        centroid: odom.transform_point(sx / n, sy / n),
                        extent,
                        points: pts
                            .iter()
                            .map(|&(x, y)| odom.transform_point(x, y))
                            .collect(),
                    });
                }
            }
            run.points.clear();
        };
        let (amin, inc) = (scan.angle_min as f64, scan.angle_increment as f64);
        let mut nan_run = 0usize;
        for (i, &r) in scan.ranges.iter().enumerate() {
            if r.is_nan() {
                nan_run += 1;
                if nan_run == BRIDGED + 1 {
                    push(&mut run, false); // the view's edge
                }
                continue;
            }
            let after_gap = nan_run > BRIDGED;
            nan_run = 0;
            let r = r as f64;
            if !(scan.is_hit(r as f32) && r <= c.range) {
                // Nothing within range on this beam: whatever ended here ended in front of it.
                push(&mut run, true);
                run.whole_start = true;
                continue;
            }
            let a = amin + inc * i as f64;
            let p = (r * a.cos(), r * a.sin());
            if after_gap {
                run.whole_start = false;
            } else if let Some(&(q, rq)) = run.last.as_ref().filter(|_| !run.points.is_empty()) {
                if (p.0 - q.0).hypot(p.1 - q.1) > c.segment_gap {
                    // The farther of the two runs may continue behind the nearer one.
                    push(&mut run, r > rq);
                    run.whole_start = r < rq;
                }
            }
            run.points.push(p);
            run.last = Some((p, r));
        }
        push(&mut run, false); // the scan's end (a 360° scan's seam lies behind the robot)
        out
    }
}

/// The run of returns being cut into a segment.
#[derive(Debug, Default)]
struct Run {
    points: Vec<(f64, f64)>,
    /// Its last return (base_link) and range.
    last: Option<((f64, f64), f64)>,
    /// The beam before its first return read farther or nothing within range.
    whole_start: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const N: usize = 720;

    /// A 360° scan from `robot` (odom) seeing the given odom points (the nearest return per
    /// beam), nothing (+inf) elsewhere.
    fn scan_of(robot: &Pose2, points: &[(f64, f64)], stamp: f64) -> LaserScan {
        let inc = 2.0 * PI / N as f64;
        let mut ranges = vec![f32::INFINITY; N];
        let to_base = robot.inverse();
        for &(x, y) in points {
            let (bx, by) = to_base.transform_point(x, y);
            let k = ((by.atan2(bx) + PI) / inc).round() as usize % N;
            ranges[k] = ranges[k].min(bx.hypot(by) as f32);
        }
        LaserScan {
            stamp,
            angle_min: -PI as f32,
            angle_increment: inc as f32,
            range_min: 0.05,
            range_max: 6.0,
            ranges,
        }
    }

    /// A person's torso: an arc of a 0.2 m circle facing the robot at the origin.
    fn torso(cx: f64, cy: f64) -> Vec<(f64, f64)> {
        let facing = cy.atan2(cx) + PI;
        (0..400)
            .map(|k| {
                let a = facing + (k as f64 / 399.0 - 0.5) * PI * 0.9;
                (cx + 0.2 * a.cos(), cy + 0.2 * a.sin())
            })
            .collect()
    }

    fn tracker() -> MovingTracker {
        MovingTracker::new(MovingConfig {
            horizon: Some(1.0),
            ..MovingConfig::default()
        })
        .expect("config")
    }

    #[test]
    fn a_walker_is_tracked_with_its_velocity() {
        // Crossing 1.5 m ahead of a standing robot at 1 m/s (+y), seen at 10 Hz.
        let mut m = tracker();
        let robot = Pose2::IDENTITY;
        for k in 0..6 {
            let t = 0.1 * k as f64;
            m.update(&robot, &scan_of(&robot, &torso(1.5, -0.8 + t), t));
        }
        let moving: Vec<_> = m.moving().collect();
        assert_eq!(moving.len(), 1, "{:?}", m.tracks());
        let v = moving[0].velocity;
        assert!(
            (v.0).abs() < 0.15 && (v.1 - 1.0).abs() < 0.15,
            "velocity {v:?}"
        );
        // Handed to DWA in the map frame of an estimate that is off by a quarter turn: the
        // points and the velocity turn with it.
        let mut out = Vec::new();
        m.obstacles_in(&robot, &robot, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].until, 1.0);
        let turned = Pose2::new(0.0, 0.0, PI / 2.0);
        let mut out2 = Vec::new();
        m.obstacles_in(&turned, &robot, &mut out2);
        let (u, w) = (out[0].velocity, out2[0].velocity);
        assert!(
            (w.0 + u.1).abs() < 1e-9 && (w.1 - u.0).abs() < 1e-9,
            "{u:?} -> {w:?}"
        );
        let (p, q) = (out[0].points[0], out2[0].points[0]);
        assert!((q.0 + p.1).abs() < 1e-9 && (q.1 - p.0).abs() < 1e-9);
        // The same scan again (no new stamp) changes nothing; off keeps nothing.
        let before = m.tracks().len();
        m.update(&robot, &scan_of(&robot, &torso(3.0, 0.0), 0.5));
        assert_eq!(m.tracks().len(), before);
        let mut off = MovingTracker::new(MovingConfig::default()).expect("config");
        off.update(&robot, &scan_of(&robot, &torso(1.5, 0.0), 0.0));
        assert!(off.tracks().is_empty());
    }

    #[test]
    fn what_stands_still_does_not_move_while_the_robot_does() {
        // A standing person and a wall seen from a robot driving and turning (odom).
        let person = torso(2.0, 0.5);
        let wall: Vec<(f64, f64)> = (0..2000).map(|k| (-1.0 + 0.002 * k as f64, -1.2)).collect();
        let mut m = tracker();
        for k in 0..10 {
            let robot = Pose2::new(0.05 * k as f64, 0.0, 0.05 * k as f64);
            let mut pts = person.clone();
            pts.extend(&wall);
            m.update(&robot, &scan_of(&robot, &pts, 0.1 * k as f64));
        }
        assert_eq!(m.moving().count(), 0, "{:?}", m.tracks());
        // The wall is too wide to track; the person is tracked, standing.
        assert!(m.tracks().iter().all(|t| t.extent <= 0.8));
        assert!(m.tracks().iter().any(|t| t.age >= 9 && t.speed() < 0.1));
    }

    #[test]
    fn a_thing_coming_into_view_is_not_read_as_moving() {
        // A standing table edge revealed by the view's edge: a NaN sector that shrinks.
        let edge: Vec<(f64, f64)> = (0..300).map(|k| (1.5, -0.3 + 0.002 * k as f64)).collect();
        let mut m = tracker();
        let robot = Pose2::IDENTITY;
        for k in 0..8 {
            let mut s = scan_of(&robot, &edge, 0.1 * k as f64);
            // Beams left of the view's edge (which sweeps from -0.15 to +0.25 rad) see nothing.
            let cut = -0.15 + 0.05 * k as f64;
            let inc = s.angle_increment as f64;
            for (i, r) in s.ranges.iter_mut().enumerate() {
                if -PI + inc * i as f64 > cut {
                    *r = f32::NAN;
                }
            }
            m.update(&robot, &s);
        }
        assert_eq!(m.moving().count(), 0, "{:?}", m.tracks());
    }

    #[test]
    fn bad_settings_are_named() {
        for bad in [
            MovingConfig {
                horizon: Some(-1.0),
                ..MovingConfig::default()
            },
            MovingConfig {
                gate: 0.0,
                ..MovingConfig::default()
            },
            MovingConfig {
                smoothing: 1.5,
                ..MovingConfig::default()
            },
        ] {
            let e = MovingTracker::new(bad).expect_err("bad").to_string();
            assert!(e.contains("moving."), "{e}");
        }
    }
}
