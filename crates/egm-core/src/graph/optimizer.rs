//! Sparse pose adjustment (Konolige et al., IROS 2010): Levenberg-Marquardt on the pose
//! graph, robust edges by iteratively reweighted least squares, the normal equations
//! assembled in 3×3 blocks straight into a compressed-column matrix and factored with
//! `nalgebra-sparse`'s sparse Cholesky (symbolic analysis once per optimisation, numeric
//! refactorisation per iteration) after a minimum-degree reordering.
//!
//! Then the consistency check: a loop closure whose Mahalanobis distance stays above a
//! bound after optimising disagrees with the rest of the graph; it is switched off and
//! the graph optimised again.

use super::ordering::minimum_degree;
use super::pose_graph::{EdgeKind, PoseGraph};
use crate::error::{EgmError, Result};
use crate::geometry::normalize_angle;
use nalgebra::DMatrix;
use nalgebra_sparse::factorization::{CscCholesky, CscSymbolicCholesky};
use nalgebra_sparse::pattern::SparsityPattern;
use serde::Serialize;

#[derive(Debug, Clone, Default, Serialize)]
pub struct OptimizeReport {
    pub iterations: usize,
    pub initial_cost: f64,
    pub final_cost: f64,
    /// Loop-closure edges switched off by the consistency check.
    pub rejected: Vec<usize>,
    pub seconds: f64,
    /// Non-zeros of the Cholesky factor (fill after reordering).
    pub factor_nonzeros: usize,
}

/// The block layout of H: per block column (in elimination order), its row blocks.
struct Layout {
    /// Block position of each variable (`None` for the fixed variable 0).
    pos: Vec<Option<usize>>,
    col_offsets: Vec<usize>,
    /// Per block column, the sorted row block positions.
    rows: Vec<Vec<usize>>,
    /// Per active edge, the value slots of (a,a), (a,b), (b,a), (b,b) (usize::MAX if fixed).
    slots: Vec<[usize; 4]>,
    /// Per block position, the slot of its diagonal block.
    diag: Vec<usize>,
}

impl Layout {
    fn new(graph: &PoseGraph, active: &[usize]) -> Self {
        let n = graph.poses.len();
        let nb = n - 1;
        let order = minimum_degree(
            nb,
            active.iter().filter_map(|&k| {
                let e = &graph.edges[k];
                (e.a > 0 && e.b > 0).then(|| (e.a - 1, e.b - 1))
            }),
        );
        let mut pos = vec![None; n];
        for (p, &v) in order.iter().enumerate() {
            pos[v + 1] = Some(p);
        }
        let mut rows: Vec<Vec<usize>> = (0..nb).map(|j| vec![j]).collect();
        for &k in active {
            let e = &graph.edges[k];
            if let (Some(a), Some(b)) = (pos[e.a], pos[e.b]) {
                rows[a].push(b);
                rows[b].push(a);
            }
        }
        for r in &mut rows {
            r.sort_unstable();
            r.dedup();
        }
        let mut col_offsets = Vec::with_capacity(3 * nb + 1);
        col_offsets.push(0);
        for r in &rows {
            for _ in 0..3 {
                let last = *col_offsets.last().unwrap_or(&0);
                col_offsets.push(last + 3 * r.len());
            }
        }
        // Slot = (block column, index of the row block inside it).
        let slot = |rows: &Vec<Vec<usize>>, i: usize, j: usize| -> usize {
            // Always present: the rows were built from the same edges.
            encode(j, rows[j].binary_search(&i).unwrap_or(0))
        };
        let slots = active
            .iter()
            .map(|&k| {
                let e = &graph.edges[k];
                match (pos[e.a], pos[e.b]) {
                    (Some(a), Some(b)) => [
                        slot(&rows, a, a),
                        slot(&rows, a, b),
                        slot(&rows, b, a),
                        slot(&rows, b, b),
                    ],
                    (None, Some(b)) => [usize::MAX, usize::MAX, usize::MAX, slot(&rows, b, b)],
                    (Some(a), None) => [slot(&rows, a, a), usize::MAX, usize::MAX, usize::MAX],
                    (None, None) => [usize::MAX; 4],
                }
            })
            .collect();
        let diag = (0..nb).map(|j| slot(&rows, j, j)).collect();
        Layout {
            pos,
            col_offsets,
            rows,
            slots,
            diag,
        }
    }

    fn pattern(&self) -> Result<SparsityPattern> {
        let n = self.col_offsets.len() - 1;
        let mut idx = Vec::with_capacity(*self.col_offsets.last().unwrap_or(&0));
        for r in &self.rows {
            for _ in 0..3 {
                for &i in r {
                    idx.extend([3 * i, 3 * i + 1, 3 * i + 2]);
                }
            }
        }
        SparsityPattern::try_from_offsets_and_indices(n, n, self.col_offsets.clone(), idx)
            .map_err(|e| EgmError::invalid("pose graph layout", n, e.to_string()))
    }

    /// Adds the 3×3 block `m` (row r, col c) at `slot`.
    #[inline]
    fn add(&self, values: &mut [f64], slot: usize, m: &[[f64; 3]; 3]) {
        let (j, s) = decode(slot);
        for (c, off) in self.col_offsets[3 * j..3 * j + 3].iter().enumerate() {
            let base = off + 3 * s;
            for r in 0..3 {
                values[base + r] += m[r][c];
            }
        }
    }
}

#[inline]
fn encode(j: usize, s: usize) -> usize {
    (j << 24) | s
}

#[inline]
fn decode(slot: usize) -> (usize, usize) {
    (slot >> 24, slot & ((1 << 24) - 1))
}

/// Jᵀ W K for 3×3 J, K and diagonal W.
#[inline]
fn jtwk(j: &[[f64; 3]; 3], w: &[f64; 3], k: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|i| j[i][r] * w[i] * k[i][c]).sum();
        }
    }
    m
}

/// Levenberg-Marquardt on the active edges; variable 0 stays fixed.
pub fn optimize(graph: &mut PoseGraph, max_iterations: usize) -> Result<OptimizeReport> {
    let t0 = std::time::Instant::now();
    let mut report = OptimizeReport::default();
    let n = graph.poses.len();
    let active: Vec<usize> = (0..graph.edges.len())
        .filter(|&k| graph.edges[k].active)
        .collect();
    report.initial_cost = graph.cost();
    report.final_cost = report.initial_cost;
    if n < 2 || active.is_empty() {
        return Ok(report);
    }
    let layout = Layout::new(graph, &active);
    let pattern = layout.pattern()?;
    let dim = 3 * (n - 1);
    let symbolic = CscSymbolicCholesky::factor(pattern);
    report.factor_nonzeros = symbolic.l_pattern().nnz();
    let mut chol: Option<CscCholesky<f64>> = None;
    let nnz = *layout.col_offsets.last().unwrap_or(&0);
    let mut values = vec![0.0; nnz];
    let mut rhs = DMatrix::<f64>::zeros(dim, 1);
    let mut cost = report.initial_cost;
    let mut lambda = 1e-5;
    let assemble = |graph: &PoseGraph, values: &mut Vec<f64>, rhs: &mut DMatrix<f64>| {
        values.iter_mut().for_each(|v| *v = 0.0);
        rhs.fill(0.0);
        for (slots, &k) in layout.slots.iter().zip(&active) {
            let e = &graph.edges[k];
            let (pa, pb) = (&graph.poses[e.a], &graph.poses[e.b]);
            let r = e.residual(pa, pb);
            let s = (0..3).map(|i| r[i] * r[i] * e.info[i]).sum::<f64>().sqrt();
            let w = e.kernel.weight(s);
            let wi = [w * e.info[0], w * e.info[1], w * e.info[2]];
            let (ja, jb) = e.jacobians(pa, pb);
            for (slot, (j, k)) in slots
                .iter()
                .zip([(&ja, &ja), (&ja, &jb), (&jb, &ja), (&jb, &jb)])
            {
                if *slot != usize::MAX {
                    layout.add(values, *slot, &jtwk(j, &wi, k));
                }
            }
            for (var, j) in [(e.a, &ja), (e.b, &jb)] {
                if let Some(p) = layout.pos[var] {
                    for c in 0..3 {
                        rhs[3 * p + c] -= (0..3).map(|i| j[i][c] * wi[i] * r[i]).sum::<f64>();
                    }
                }
            }
        }
    };
    assemble(graph, &mut values, &mut rhs);
    let diag_entries: Vec<usize> = layout
        .diag
        .iter()
        .flat_map(|&slot| {
            let (j, s) = decode(slot);
            (0..3).map(move |c| (j, s, c))
        })
        .map(|(j, s, c)| layout.col_offsets[3 * j + c] + 3 * s + c)
        .collect();
    let mut damped = values.clone();
    while report.iterations < max_iterations {
        report.iterations += 1;
        damped.copy_from_slice(&values);
        for &d in &diag_entries {
            damped[d] += lambda * values[d].max(1e-9) + 1e-12;
        }
        let factored = match chol.as_mut() {
            Some(c) => c.refactor(&damped).is_ok(),
            None => match CscCholesky::factor_numerical(symbolic.clone(), &damped) {
                Ok(c) => {
                    chol = Some(c);
                    true
                }
                Err(_) => false,
            },
        };
        if !factored {
            lambda *= 10.0;
            if lambda > 1e8 {
                break;
            }
            continue;
        }
        let Some(c) = chol.as_ref() else { break };
        let step = c.solve(&rhs);
        let saved = graph.poses.clone();
        for (var, p) in layout.pos.iter().enumerate() {
            if let Some(p) = *p {
                let q = &mut graph.poses[var];
                q.x += step[3 * p];
                q.y += step[3 * p + 1];
                q.theta = normalize_angle(q.theta + step[3 * p + 2]);
            }
        }
        let new_cost = graph.cost();
        if new_cost.is_finite() && new_cost < cost {
            let gain = (cost - new_cost) / cost.max(1e-300);
            cost = new_cost;
            lambda = (lambda / 3.0).max(1e-9);
            if gain < 1e-7 {
                break;
            }
            assemble(graph, &mut values, &mut rhs);
        } else {
            graph.poses = saved;
            lambda *= 10.0;
            if lambda > 1e8 {
                break;
            }
        }
    }
    report.final_cost = cost;
    report.seconds = t0.elapsed().as_secs_f64();
    Ok(report)
}

/// Optimises, switches off the loop closures still farther than `reject_distance`
/// (Mahalanobis) from agreement, and repeats up to `rounds` times.
pub fn optimize_consistent(
    graph: &mut PoseGraph,
    max_iterations: usize,
    reject_distance: f64,
    rounds: usize,
) -> Result<OptimizeReport> {
    let mut total = optimize(graph, max_iterations)?;
    for _ in 0..rounds {
        let bad: Vec<usize> = graph
            .edges
            .iter()
            .enumerate()
            .filter(|(_, e)| {
                e.active
                    && e.kind == EdgeKind::LoopClosure
                    && e.distance(&graph.poses[e.a], &graph.poses[e.b]) > reject_distance
            })
            .map(|(k, _)| k)
            .collect();
        if bad.is_empty() {
            break;
        }
        for &k in &bad {
            graph.edges[k].active = false;
        }
        total.rejected.extend(bad);
        let r = optimize(graph, max_iterations)?;
        total.iterations += r.iterations;
        total.final_cost = r.final_cost;
        total.seconds += r.seconds;
        total.factor_nonzeros = r.factor_nonzeros;
    }
    Ok(total)
}
