//! GMapping's proposal: greedy hill climbing on the score, moving the pose by ±`linear_step`
//! in x and y and ±`angular_step` in θ, halving both when no move improves, for
//! `iterations` halvings. Sub-cell accurate because the score uses the cells' hit means.

use super::{evaluate, MatchResult, PreparedScan, ScanMatcher, ScoreConfig};
use crate::geometry::{normalize_angle, Pose2};
use crate::grid::SlamGrid;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default)]
pub struct HillClimbMatcher {
    /// Initial translation step (m) (GMapping `lstep`).
    pub linear_step: f64,
    /// Initial rotation step (rad) (GMapping `astep`).
    pub angular_step: f64,
    /// Number of step halvings (GMapping `iterations`).
    pub iterations: u32,
    pub score: ScoreConfig,
}

impl Default for HillClimbMatcher {
    fn default() -> Self {
        HillClimbMatcher {
            linear_step: 0.05,
            angular_step: 0.05,
            iterations: 5,
            score: ScoreConfig::default(),
        }
    }
}

impl HillClimbMatcher {
    /// A search over headings after the climb: `climbed` is [`ScanMatcher::refine`]'s
    /// result from `guess`; the guess turned by every multiple of `angular_step` within
    /// ±`half_width` (rad) is scored, and when the best of them is not the guess a second
    /// climb starts there; the better-scoring climb wins. A climb only follows the score
    /// uphill from its start, so a heading slip of the odometry beyond a few steps (a robot
    /// spinning on a slippery floor) is otherwise never undone.
    pub fn refine_turned(
        &self,
        grid: &SlamGrid,
        scan: &PreparedScan,
        guess: Pose2,
        half_width: f64,
        climbed: MatchResult,
    ) -> MatchResult {
        let k = (half_width / self.angular_step).floor() as i32;
        if k < 1 {
            return climbed;
        }
        let eval = |p: &Pose2| evaluate(grid, scan, p, &self.score).score;
        let turned = |i: i32| {
            let theta = normalize_angle(guess.theta + i as f64 * self.angular_step);
            Pose2::new(guess.x, guess.y, theta)
        };
        let (mut best_i, mut best_score) = (0, eval(&guess));
        for i in (-k..=k).filter(|&i| i != 0) {
            let s = eval(&turned(i));
            if s > best_score {
                (best_i, best_score) = (i, s);
            }
        }
        let searched = 2 * k as u32 + 1;
        let other = (best_i != 0).then(|| self.refine(grid, scan, turned(best_i)));
        let evaluations = climbed.evaluations + searched + other.map_or(0, |o| o.evaluations);
        let better = match other {
            Some(o) if o.score > climbed.score => o,
            _ => climbed,
        };
        MatchResult {
            evaluations,
            ..better
        }
    }
}

impl ScanMatcher for HillClimbMatcher {
    fn refine(&self, grid: &SlamGrid, scan: &PreparedScan, guess: Pose2) -> MatchResult {
        let eval = |p: &Pose2| evaluate(grid, scan, p, &self.score).score;
        let mut best = guess;
        let mut best_score = eval(&best);
        let mut evaluations = 1;
        let (mut ls, mut las) = (self.linear_step, self.angular_step);
        let mut halvings = 0;
        // The cap only guards against a pathological ridge; normal climbs use far fewer.
        // The move that undoes the last accepted one leads back to a pose whose score is
        // known to be lower: skipping it saves a sixth of the evaluations, same result.
        let mut undo: Option<usize> = None;
        while halvings < self.iterations && evaluations < 600 {
            let moves = [
                (ls, 0.0, 0.0),
                (-ls, 0.0, 0.0),
                (0.0, ls, 0.0),
                (0.0, -ls, 0.0),
                (0.0, 0.0, las),
                (0.0, 0.0, -las),
            ];
            let mut step_best = None;
            let mut step_score = best_score;
            for (i, (dx, dy, dt)) in moves.into_iter().enumerate() {
                if undo == Some(i) {
                    continue;
                }
                let cand = Pose2::new(best.x + dx, best.y + dy, normalize_angle(best.theta + dt));
                let s = eval(&cand);
                evaluations += 1;
                if s > step_score {
                    step_score = s;
                    step_best = Some((i, cand));
                }
            }
            match step_best {
                Some((i, cand)) => {
                    best = cand;
                    best_score = step_score;
                    undo = Some(i ^ 1);
                }
                None => {
                    ls *= 0.5;
                    las *= 0.5;
                    halvings += 1;
                    undo = None;
                }
            }
        }
        let final_eval = evaluate(grid, scan, &best, &self.score);
        MatchResult {
            pose: best,
            score: final_eval.score,
            log_likelihood: final_eval.log_likelihood,
            evaluations,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::drive;

    #[test]
    fn the_heading_search_undoes_a_slip_the_climb_cannot() {
        // The synthetic room mapped from the first 40 scans at their true poses.
        let d = drive(1);
        let mut grid = SlamGrid::new(0.05, 0.25);
        for k in 0..40 {
            let s = PreparedScan::new(&d.scans[k], &Pose2::IDENTITY, 30.0, 0.05, 0, 0.0);
            let t = d.truth[k];
            let ends: Vec<(f64, f64)> = s
                .rays
                .iter()
                .map(|&(x, y)| t.transform_point(x, y))
                .collect();
            grid.integrate(
                t.transform_point(s.origin.0, s.origin.1),
                &ends,
                &s.ray_hit,
                0.0,
            );
        }
        let k = 20;
        let scan = PreparedScan::new(&d.scans[k], &Pose2::IDENTITY, 30.0, 0.05, 0, 0.0);
        let truth = d.truth[k];
        let err = |p: Pose2| normalize_angle(p.theta - truth.theta).abs().to_degrees();
        // 30° off: beyond what the climb recovers in this room (it does up to about 20°).
        let guess = Pose2::new(truth.x, truth.y, truth.theta + 30f64.to_radians());
        let m = HillClimbMatcher::default();
        let plain = m.refine(&grid, &scan, guess);
        let searched = m.refine_turned(&grid, &scan, guess, 35f64.to_radians(), plain);
        assert!(
            err(plain.pose) > 5.0,
            "the climb alone: {}°",
            err(plain.pose)
        );
        assert!(
            err(searched.pose) < 1.0,
            "with the search: {}°",
            err(searched.pose)
        );
        assert!(searched.score > plain.score && searched.evaluations > plain.evaluations);
        // A zero width is the climb.
        let same = m.refine_turned(&grid, &scan, guess, 0.0, plain);
        assert_eq!(
            (same.pose, same.evaluations),
            (plain.pose, plain.evaluations)
        );
    }
}
