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
