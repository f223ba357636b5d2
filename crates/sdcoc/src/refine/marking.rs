//! Where [`super::refine`] inserts nodes: the marking of cells under the node budget, the
//! midpoint and graded splits, and the goal-oriented weights from closed-loop runs.

use super::{Goal, Marking, RefineConfig, RefineStop};
use crate::grid::{Axis, Grid};
use crate::problem::Problem;
use crate::{Result, TransitionMatrix};

/// The per-axis limits of [`refine`], resolved against the initial grid.
pub(super) struct Limits {
    pub(super) min_width: Vec<f64>,
    pub(super) allowed: Vec<bool>,
}

/// The cells to split, per axis (in decreasing indicator order), or why none is.
pub(super) fn plan_insertions(
    grid: &Grid,
    ind: &[Vec<f64>],
    cfg: &RefineConfig,
    limits: &Limits,
) -> std::result::Result<Vec<Vec<usize>>, RefineStop> {
    let d = grid.dim();
    let mut candidates = Vec::new();
    let mut blocked = false;
    for a in (0..d).filter(|&a| limits.allowed[a]) {
        let p = grid.axes()[a].points();
        for (c, &e) in ind[a].iter().enumerate() {
            let (lo, hi) = (p[c], p[c + 1]);
            let m = lo + 0.5 * (hi - lo);
            if 0.5 * (hi - lo) >= limits.min_width[a] && lo < m && m < hi {
                candidates.push((e, a, c));
            } else if e >= cfg.tolerance {
                blocked = true;
            }
        }
    }
    // The largest indicator per axis (all axes alike under `Marking::Global`).
    let mut top = vec![0.0f64; d];
    for &(e, a, _) in &candidates {
        top[a] = top[a].max(e);
    }
    if cfg.marking == Marking::Global {
        let all = top.iter().fold(0.0f64, |m, &t| m.max(t));
        top.fill(all);
    }
    candidates.retain(|&(e, a, _)| e >= cfg.tolerance.max(cfg.fraction * top[a]));
    if candidates.is_empty() {
        return Err(if blocked {
            RefineStop::MinWidth
        } else {
            RefineStop::Tolerance
        });
    }
    // Decreasing indicator relative to its axis's largest (the plain indicator under
    // `Marking::Global`, where every axis has the same largest), ties by axis and cell.
    let rel = |e: f64, a: usize| if top[a] > 0.0 { e / top[a] } else { 0.0 };
    candidates.sort_by(|x, y| {
        rel(y.0, y.1)
            .total_cmp(&rel(x.0, x.1))
            .then(y.0.total_cmp(&x.0))
            .then(x.1.cmp(&y.1))
            .then(x.2.cmp(&y.2))
    });
    let mut shape = grid.shape();
    let mut cells = vec![Vec::new(); d];
    // Nodes a split inserts (at most, for a graded split).
    let per = cfg.split.nodes_per_cell();
    for (_, a, c) in candidates {
        shape[a] += per;
        let total = shape.iter().try_fold(1usize, |t, &n| t.checked_mul(n));
        if total.is_some_and(|t| t <= cfg.max_nodes) {
            cells[a].push(c);
        } else {
            shape[a] -= per;
        }
    }
    if cells.iter().all(Vec::is_empty) {
        return Err(RefineStop::NodeBudget);
    }
    Ok(cells)
}

/// `grid` with the midpoint of each listed cell inserted into its axis.
pub(super) fn insert_midpoints(grid: &Grid, cells: &[Vec<usize>]) -> Result<Grid> {
    let axes = grid
        .axes()
        .iter()
        .zip(cells)
        .map(|(axis, cs)| {
            let p = axis.points();
            let mut pts = p.to_vec();
            pts.extend(cs.iter().map(|&c| p[c] + 0.5 * (p[c + 1] - p[c])));
            pts.sort_by(f64::total_cmp);
            Axis::new(pts)
        })
        .collect::<Result<_>>()?;
    Grid::new(axes)
}

/// Per axis and cell, the share of the closed-loop time spent in that cell by runs from the
/// goal's starts under the policy of `solution` (see [`RefineConfig::goal`]).
pub(super) fn goal_weights<P: Problem>(
    problem: &P,
    solution: &crate::Solution,
    chain: &TransitionMatrix,
    goal: &Goal,
) -> Result<Vec<Vec<f64>>> {
    use crate::montecarlo::{Disturbance, InitialDisturbance, MonteCarloConfig, simulate};
    let grid = &solution.grid;
    let d = grid.dim();
    let policy = crate::policy::Policy::from_solution(problem, solution)?;
    let init = InitialDisturbance::Distribution(goal.initial.clone());
    let mut counts: Vec<Vec<f64>> = grid.axes().iter().map(|a| vec![0.0; a.len() - 1]).collect();
    let mut total = 0.0;
    for x0 in &goal.starts {
        let mc = simulate(
            problem,
            &policy,
            Disturbance::Chain {
                chain,
                initial: &init,
            },
            x0,
            &MonteCarloConfig {
                runs: goal.runs,
                seed: goal.seed,
                max_steps: goal.max_steps,
                record_trajectories: true,
            },
        )?;
        for t in mc.trajectories.iter().flatten() {
            for x in t.x.chunks_exact(d) {
                for (a, axis) in grid.axes().iter().enumerate() {
                    counts[a][axis.locate(x[a]).0] += 1.0;
                }
                total += 1.0;
            }
        }
    }
    if total > 0.0 {
        for c in counts.iter_mut().flatten() {
            *c /= total;
        }
    }
    // The value is read by interpolation at the starts themselves: each start's cell gets
    // the start's share on top of the time share.
    let share = 1.0 / goal.starts.len() as f64;
    for x0 in &goal.starts {
        for (a, axis) in grid.axes().iter().enumerate() {
            counts[a][axis.locate(x0[a]).0] += share;
        }
    }
    Ok(counts)
}

/// The largest `|dV/dx_a|` over the cell `c` of axis `a` (over the lines along `a` and the
/// disturbances where both its nodes are admissible); `+inf` outside the axis.
fn cell_slope<P: Problem>(
    problem: &P,
    grid: &Grid,
    value: &[f64],
    a: usize,
    c: Option<usize>,
) -> f64 {
    let axis = &grid.axes()[a];
    let Some(c) = c.filter(|&c| c + 1 < axis.len()) else {
        return f64::INFINITY;
    };
    let (n, n_a, stride) = (grid.n_nodes(), axis.len(), grid.strides()[a]);
    let h = axis.points()[c + 1] - axis.points()[c];
    let (mut x, mut y) = (vec![0.0; grid.dim()], vec![0.0; grid.dim()]);
    let mut slope = 0.0f64;
    for l in 0..n / n_a {
        let k0 = (l / stride) * stride * n_a + l % stride + c * stride;
        let k1 = k0 + stride;
        grid.node_into(k0, &mut x);
        grid.node_into(k1, &mut y);
        for w in 0..problem.n_disturbances() {
            if problem.admissible(&x, w) && problem.admissible(&y, w) {
                slope = slope.max((value[w * n + k1] - value[w * n + k0]).abs() / h);
            }
        }
    }
    slope
}

/// `grid` with each listed cell split by [`super::Split::Graded`] (`levels` 2) or
/// [`super::Split::Graded3`] (`levels` 3): nodes at `h / 2`, `h / 4`, ..., `h / 2^levels`
/// from the cell's steep end, `h` its width (a node closer than the axis' minimum width to the
/// steep end is left out; the midpoint is always inserted).
pub(super) fn insert_graded<P: Problem>(
    problem: &P,
    grid: &Grid,
    value: &[f64],
    cells: &[Vec<usize>],
    limits: &Limits,
    levels: u32,
) -> Result<Grid> {
    let axes = grid
        .axes()
        .iter()
        .zip(cells)
        .enumerate()
        .map(|(a, (axis, cs))| {
            let p = axis.points();
            let mut pts = p.to_vec();
            for &c in cs {
                let (lo, hi) = (p[c], p[c + 1]);
                let left = cell_slope(problem, grid, value, a, c.checked_sub(1));
                let right = cell_slope(problem, grid, value, a, Some(c + 1));
                let h = hi - lo;
                pts.push(lo + 0.5 * h);
                for k in 2..=levels {
                    let off = h / f64::from(1u32 << k);
                    let q = if left >= right { lo + off } else { hi - off };
                    if off >= limits.min_width[a] && lo < q && q < hi {
                        pts.push(q);
                    }
                }
            }
            pts.sort_by(f64::total_cmp);
            pts.dedup();
            Axis::new(pts)
        })
        .collect::<Result<_>>()?;
    Grid::new(axes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refine::RefineConfig;
    use crate::test_problems::BoundaryLayer;

    /// The graded splits put their nodes at `h / 2`, `h / 4` (and `h / 8`) from the steep end:
    /// the axis's edge for the first cell, the side of the steeper neighbour otherwise.
    #[test]
    fn graded_splits_place_their_nodes_toward_the_steep_end() {
        let bl = BoundaryLayer::new(0.01).unwrap();
        let grid = bl.grid(11).unwrap();
        // A jump across cell 7 (0.7 to 0.8): its left neighbour, cell 6, is steep on its right.
        let mut value = vec![0.0; 11];
        value[8] = 10.0;
        let limits = Limits {
            min_width: vec![1e-6],
            allowed: vec![true],
        };
        let inserted = |levels| {
            let g = insert_graded(&bl, &grid, &value, &[vec![0, 5, 6]], &limits, levels).unwrap();
            let old = grid.axes()[0].points();
            let new: Vec<f64> = g.axes()[0]
                .points()
                .iter()
                .copied()
                .filter(|p| old.iter().all(|o| (o - p).abs() > 1e-12))
                .collect();
            new
        };
        let expect2 = [0.025, 0.05, 0.525, 0.55, 0.65, 0.675];
        let expect3 = [
            0.0125, 0.025, 0.05, 0.5125, 0.525, 0.55, 0.65, 0.675, 0.6875,
        ];
        for (levels, expect) in [(2, &expect2[..]), (3, &expect3[..])] {
            let got = inserted(levels);
            assert_eq!(got.len(), expect.len(), "levels {levels}: {got:?}");
            for (a, b) in got.iter().zip(expect) {
                assert!((a - b).abs() < 1e-12, "levels {levels}: {got:?}");
            }
        }
    }

    #[test]
    fn planning_skips_what_does_not_fit() {
        let grid = Grid::from_points(vec![vec![0.0, 1.0, 2.0], vec![0.0, 1.0]]).unwrap();
        let ind = vec![vec![5.0, 4.0], vec![3.0]];
        let limits = Limits {
            min_width: vec![0.1, 0.1],
            allowed: vec![true, true],
        };
        let cfg = |max_nodes, fraction| RefineConfig {
            max_nodes,
            fraction,
            ..Default::default()
        };
        let plan = |c: &RefineConfig, l: &Limits| plan_insertions(&grid, &ind, c, l);
        // Marked: indicators >= max(1, 0.5 * 5); all fit in 15 = 5 x 3 nodes.
        assert_eq!(plan(&cfg(15, 0.5), &limits), Ok(vec![vec![0, 1], vec![0]]));
        assert_eq!(plan(&cfg(14, 0.5), &limits), Ok(vec![vec![0, 1], vec![]]));
        assert_eq!(plan(&cfg(12, 1.0), &limits), Ok(vec![vec![0], vec![]]));
        // 8 nodes: one point on axis 0 (6 -> 8); a second (10) and the one on axis 1 skipped.
        assert_eq!(plan(&cfg(8, 0.5), &limits), Ok(vec![vec![0], vec![]]));
        assert_eq!(plan(&cfg(7, 0.5), &limits), Err(RefineStop::NodeBudget));
        let small = vec![vec![0.5, 0.2], vec![0.9]];
        let c = cfg(12, 0.5);
        let below = plan_insertions(&grid, &small, &c, &limits);
        assert_eq!(below, Err(RefineStop::Tolerance));
        let narrow = Limits {
            min_width: vec![0.6, 0.6],
            allowed: limits.allowed.clone(),
        };
        assert_eq!(plan(&c, &narrow), Err(RefineStop::MinWidth));
        // Per axis: axis 1's 0.9 is its own largest, so it is marked beside axis 0's 5 and 4;
        // globally it is below 0.5 x 5 and never marked.
        let tol = |marking| RefineConfig {
            tolerance: 0.5,
            marking,
            ..cfg(15, 0.5)
        };
        let mixed = vec![vec![5.0, 4.0], vec![0.9]];
        let global = plan_insertions(&grid, &mixed, &tol(Marking::Global), &limits);
        assert_eq!(global, Ok(vec![vec![0, 1], vec![]]));
        let per_axis = plan_insertions(&grid, &mixed, &tol(Marking::PerAxis), &limits);
        assert_eq!(per_axis, Ok(vec![vec![0, 1], vec![0]]));
        // Under a budget of one insertion the ranks tie (each axis's largest is 1): the larger
        // indicator goes first.
        let one = RefineConfig {
            max_nodes: 8,
            ..tol(Marking::PerAxis)
        };
        assert_eq!(
            plan_insertions(&grid, &mixed, &one, &limits),
            Ok(vec![vec![0], vec![]])
        );
        // Two axes with indicators 100 times apart, room for two insertions: the small axis's
        // largest cell ranks with the large axis's largest, ahead of the large axis's second
        // (globally the second cell of axis 0 would take the room).
        let apart = vec![vec![100.0, 60.0], vec![1.0]];
        let budget = RefineConfig {
            max_nodes: 12,
            ..tol(Marking::PerAxis)
        };
        assert_eq!(
            plan_insertions(&grid, &apart, &budget, &limits),
            Ok(vec![vec![0], vec![0]])
        );
        let g = insert_midpoints(&grid, &[vec![1, 0], vec![0]]).unwrap();
        assert_eq!(g.axes()[0].points(), &[0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(g.axes()[1].points(), &[0.0, 0.5, 1.0]);
    }
}
