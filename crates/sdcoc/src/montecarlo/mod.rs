//! Monte Carlo simulation of the exit time `tau` of paper eq. (37) under a closed-loop policy.
//!
//! Each run has its own random stream: `ChaCha8Rng::seed_from_u64(seed)` with
//! `set_stream(run_index)`, so results are the same on any number of threads. A run starts at
//! `t = 0` from `(x_0, w_0)`; at each `t` it stops with `tau = t` if `(x_t, w_t)` is not
//! admissible, otherwise applies `u_t = controller(x_t, w_t, t)`; a step that returns
//! [`Transition::Exit`] stops with `tau = t + 1`; otherwise `w_{t+1}` is drawn from row `w_t`
//! of the chain (or read from a replayed sequence). A run reaching `max_steps`, or the end of
//! a replayed sequence, is *censored*: its `tau` is a lower bound.
//!
//! [`control_variate`] turns a chain-driven study's runs into an estimate of the same mean
//! with much less variance, given an approximation of the value (the solver's).

mod control_variate;

pub use control_variate::{ControlVariateEstimate, control_variate};

use crate::problem::{ExitReason, Problem, Transition};
use crate::{Error, Result, TransitionMatrix};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Draws the next chain state from a row `(j, p_ij)` (probabilities summing to 1): the first
/// `j` whose cumulative probability exceeds a uniform number in `[0, 1)`; the last `j` if
/// rounding leaves the sum short. Panics on an empty row.
pub fn sample_next<R: Rng + ?Sized>(row: &[(usize, f64)], rng: &mut R) -> usize {
    let r: f64 = rng.random();
    let mut acc = 0.0;
    for &(j, p) in row {
        acc += p;
        if r < acc {
            return j;
        }
    }
    row[row.len() - 1].0
}

/// A closed-loop controller: the control at `(x, w index, t)`.
pub trait Controller: Sync {
    /// The control to apply.
    fn control(&self, x: &[f64], w: usize, t: usize) -> usize;
}

impl<F: Fn(&[f64], usize, usize) -> usize + Sync> Controller for F {
    fn control(&self, x: &[f64], w: usize, t: usize) -> usize {
        self(x, w, t)
    }
}

/// The initial disturbance of chain-driven runs.
#[derive(Debug, Clone, PartialEq)]
pub enum InitialDisturbance {
    /// A fixed `w_0`.
    State(usize),
    /// `w_0` drawn from a distribution over the chain's states (length `n_states`, sum 1).
    Distribution(Vec<f64>),
}

/// Where the disturbance sequence comes from.
#[derive(Debug, Clone, Copy)]
pub enum Disturbance<'a> {
    /// Sampled from a chain.
    Chain {
        /// The chain.
        chain: &'a TransitionMatrix,
        /// The initial state or distribution.
        initial: &'a InitialDisturbance,
    },
    /// Replayed: `w_t = sequence[t]`; a run that outlives the sequence is censored.
    Replay(&'a [usize]),
}

/// Monte Carlo settings.
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarloConfig {
    /// Number of runs `N` (>= 1). Default 1000.
    pub runs: usize,
    /// Seed of every run's ChaCha8 stream. Default 0.
    pub seed: u64,
    /// A run still admissible after this many steps is stopped and censored. Default 1 000 000.
    pub max_steps: usize,
    /// Record each run's trajectory. Default false.
    pub record_trajectories: bool,
}

impl Default for MonteCarloConfig {
    fn default() -> Self {
        Self {
            runs: 1000,
            seed: 0,
            max_steps: 1_000_000,
            record_trajectories: false,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    /// `(x_tau, w_tau)` is not admissible, for this reason.
    Inadmissible(ExitReason),
    /// The step at `tau - 1` returned an exit.
    Exit(ExitReason),
    /// Stopped at the step cap or the end of a replayed sequence: `tau` is a lower bound.
    Censored,
}

/// One run's outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOutcome {
    /// The exit time `tau` (steps).
    pub exit_time: usize,
    /// The sum of the rewards earned, `sum_{t < tau} r_t` (undiscounted; equals `tau` for the
    /// default reward 1).
    pub total_reward: f64,
    /// How it ended.
    pub end: RunEnd,
}

impl RunOutcome {
    /// Whether the run was censored.
    pub fn censored(&self) -> bool {
        matches!(self.end, RunEnd::Censored)
    }
}

/// One run's trajectory: `x_t` (flattened, `dim` per step), `w_t` and `u_t` for
/// `t = 0..len`; when the run ends on an inadmissible `(x, w)` or is censored, `x` and `w` also
/// hold that final state (one more entry than `u`); when it ends on a [`Transition::Exit`] step
/// they hold as many entries as `u`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// States, `dim` values per time step.
    pub x: Vec<f64>,
    /// Disturbance indices.
    pub w: Vec<usize>,
    /// Controls applied.
    pub u: Vec<usize>,
}

/// Results of a Monte Carlo study.
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarloResult {
    /// Each run's outcome, in run order.
    pub runs: Vec<RunOutcome>,
    /// Mean exit time (censored runs counted at their censoring time).
    pub mean: f64,
    /// Sample standard deviation of the exit time (0 for one run).
    pub std_dev: f64,
    /// 95% confidence interval of the mean, `mean -+ 1.96 std_dev / sqrt(N)`.
    pub ci95: (f64, f64),
    /// Number of censored runs.
    pub n_censored: usize,
    /// Trajectories (when recorded), in run order.
    pub trajectories: Option<Vec<Trajectory>>,
}

/// Simulates `cfg.runs` closed-loop runs from `x0` in parallel.
///
/// ```
/// use sdcoc::montecarlo::{simulate, Disturbance, InitialDisturbance, MonteCarloConfig};
/// use sdcoc::test_problems::RandomWalk;
/// let rw = RandomWalk::new(4).unwrap();
/// let chain = rw.chain();
/// let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
/// let d = Disturbance::Chain { chain: &chain, initial: &init };
/// let cfg = MonteCarloConfig { runs: 4000, seed: 7, ..Default::default() };
/// let r = simulate(&rw, &|_: &[f64], _, _| 0, d, &[2.0], &cfg).unwrap();
/// assert!((r.mean - 4.0).abs() < 0.3);
/// ```
pub fn simulate<P: Problem, C: Controller + ?Sized>(
    problem: &P,
    controller: &C,
    disturbance: Disturbance<'_>,
    x0: &[f64],
    cfg: &MonteCarloConfig,
) -> Result<MonteCarloResult> {
    if cfg.runs == 0 {
        return Err(Error::InvalidParameter {
            name: "runs".into(),
            value: "0".into(),
            reason: "must be >= 1".into(),
        });
    }
    if x0.len() != problem.dim() {
        return Err(Error::Mismatch(format!(
            "initial state has {} coordinates, the problem {}",
            x0.len(),
            problem.dim()
        )));
    }
    let nw = problem.n_disturbances();
    match disturbance {
        Disturbance::Chain { chain, initial } => {
            if chain.n_states() != nw {
                return Err(Error::Mismatch(format!(
                    "chain has {} states, the problem {nw} disturbances",
                    chain.n_states()
                )));
            }
            match initial {
                InitialDisturbance::State(w) if *w >= nw => {
                    return Err(Error::InvalidParameter {
                        name: "initial disturbance".into(),
                        value: w.to_string(),
                        reason: format!("must be < {nw}"),
                    });
                }
                InitialDisturbance::Distribution(p) => {
                    let sum: f64 = p.iter().sum();
                    if p.len() != nw
                        || p.iter().any(|v| v.is_nan() || *v < 0.0)
                        || (sum - 1.0).abs() > 1e-9
                    {
                        return Err(Error::InvalidParameter {
                            name: "initial distribution".into(),
                            value: format!("{p:?}"),
                            reason: format!("must be {nw} non-negative numbers summing to 1"),
                        });
                    }
                }
                _ => {}
            }
        }
        Disturbance::Replay(seq) => {
            if let Some(w) = seq.iter().find(|&&w| w >= nw) {
                return Err(Error::InvalidParameter {
                    name: "replayed disturbance".into(),
                    value: w.to_string(),
                    reason: format!("must be < {nw}"),
                });
            }
        }
    }
    let out: Vec<(RunOutcome, Option<Trajectory>)> = (0..cfg.runs)
        .into_par_iter()
        .map(|r| run_one(problem, controller, disturbance, x0, cfg, r as u64))
        .collect();
    let (runs, trajs): (Vec<_>, Vec<_>) = out.into_iter().unzip();
    let n = runs.len() as f64;
    let exit_times: Vec<f64> = runs.iter().map(|r| r.exit_time as f64).collect();
    let (mean, var) = control_variate::mean_var(&exit_times);
    let std_dev = var.sqrt();
    let half = 1.96 * std_dev / n.sqrt();
    Ok(MonteCarloResult {
        n_censored: runs.iter().filter(|r| r.censored()).count(),
        runs,
        mean,
        std_dev,
        ci95: (mean - half, mean + half),
        trajectories: if cfg.record_trajectories {
            Some(trajs.into_iter().map(Option::unwrap_or_default).collect())
        } else {
            None
        },
    })
}

/// The random stream of run `run`: `ChaCha8Rng::seed_from_u64(seed)` on stream `run`.
pub fn run_rng(seed: u64, run: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(run);
    rng
}

fn run_one<P: Problem, C: Controller + ?Sized>(
    problem: &P,
    controller: &C,
    disturbance: Disturbance<'_>,
    x0: &[f64],
    cfg: &MonteCarloConfig,
    run: u64,
) -> (RunOutcome, Option<Trajectory>) {
    let mut rng = run_rng(cfg.seed, run);
    let w0 = match disturbance {
        Disturbance::Chain { initial, .. } => Some(initial_state(initial, &mut rng)),
        Disturbance::Replay(seq) => seq.first().copied(),
    };
    let next_w = |t: usize, w: usize| match disturbance {
        Disturbance::Chain { chain, .. } => Some(sample_next(chain.row(w), &mut rng)),
        Disturbance::Replay(seq) => seq.get(t).copied(),
    };
    let mut control = |x: &[f64], w: usize, t: usize| controller.control(x, w, t);
    run_core(
        problem,
        &mut control,
        w0,
        next_w,
        x0,
        cfg.max_steps,
        cfg.record_trajectories,
    )
}

/// Draws `w_0` (a fixed state, or from the distribution with one uniform draw).
fn initial_state<R: Rng + ?Sized>(initial: &InitialDisturbance, rng: &mut R) -> usize {
    match initial {
        InitialDisturbance::State(w) => *w,
        InitialDisturbance::Distribution(p) => {
            let row: Vec<(usize, f64)> = p.iter().copied().enumerate().collect();
            sample_next(&row, rng)
        }
    }
}

/// The disturbance sequence `w_0, ..., w_{len-1}` that run `run` of [`simulate`] with
/// [`Disturbance::Chain`] and seed `seed` draws: replaying it with [`run_sequence`] or
/// [`Disturbance::Replay`] gives that run's outcome exactly (the random stream is used for
/// nothing else). This is how several controllers are flown on the same sequences. The
/// inputs are not checked here: `initial` must be valid for `chain` (as [`simulate`] checks).
///
/// ```
/// use sdcoc::montecarlo::{disturbance_sequence, InitialDisturbance};
/// use sdcoc::TransitionMatrix;
/// let chain = TransitionMatrix::from_rows(vec![vec![(1, 1.0)], vec![(0, 1.0)]]).unwrap();
/// let seq = disturbance_sequence(&chain, &InitialDisturbance::State(0), 1, 0, 5);
/// assert_eq!(seq, vec![0, 1, 0, 1, 0]);
/// ```
pub fn disturbance_sequence(
    chain: &TransitionMatrix,
    initial: &InitialDisturbance,
    seed: u64,
    run: u64,
    len: usize,
) -> Vec<usize> {
    let mut rng = run_rng(seed, run);
    let mut seq = Vec::with_capacity(len);
    if len == 0 {
        return seq;
    }
    let mut w = initial_state(initial, &mut rng);
    seq.push(w);
    while seq.len() < len {
        w = sample_next(chain.row(w), &mut rng);
        seq.push(w);
    }
    seq
}

/// One run on a given disturbance sequence with a controller that may keep state between
/// steps (a hysteresis, an integrator): `control(x_t, w_t, t)` is called once per step, in
/// order. The run follows the rules of [`simulate`] with [`Disturbance::Replay`]: censored at
/// `max_steps` or at the end of `sequence`. Disturbance indices are not checked here; an index
/// out of the problem's range is the problem's to handle.
pub fn run_sequence<P: Problem, C: FnMut(&[f64], usize, usize) -> usize>(
    problem: &P,
    mut control: C,
    sequence: &[usize],
    x0: &[f64],
    max_steps: usize,
    record_trajectory: bool,
) -> (RunOutcome, Option<Trajectory>) {
    run_core(
        problem,
        &mut control,
        sequence.first().copied(),
        |t, _| sequence.get(t).copied(),
        x0,
        max_steps,
        record_trajectory,
    )
}

/// The loop of one run: `w0` the first disturbance (`None`: an empty replay, censored at 0),
/// `next_w(t, w_{t-1})` the disturbance at `t >= 1` (`None`: the sequence ended, censored).
fn run_core<P: Problem, C: FnMut(&[f64], usize, usize) -> usize + ?Sized>(
    problem: &P,
    control: &mut C,
    w0: Option<usize>,
    mut next_w: impl FnMut(usize, usize) -> Option<usize>,
    x0: &[f64],
    max_steps: usize,
    record: bool,
) -> (RunOutcome, Option<Trajectory>) {
    let mut traj = record.then(Trajectory::default);
    let Some(mut w) = w0 else {
        let o = RunOutcome {
            exit_time: 0,
            total_reward: 0.0,
            end: RunEnd::Censored,
        };
        return (o, traj);
    };
    let mut x = x0.to_vec();
    let mut next = vec![0.0; x.len()];
    let mut total = 0.0;
    let mut t = 0usize;
    let end = loop {
        if let Some(tr) = traj.as_mut() {
            tr.x.extend_from_slice(&x);
            tr.w.push(w);
        }
        if !problem.admissible(&x, w) {
            break RunEnd::Inadmissible(problem.inadmissibility_reason(&x, w));
        }
        if t >= max_steps {
            break RunEnd::Censored;
        }
        let u = control(&x, w, t);
        if let Some(tr) = traj.as_mut() {
            tr.u.push(u);
        }
        total += problem.reward(&x, u, w);
        let step = problem.step(&x, u, w, &mut next);
        t += 1;
        if let Transition::Exit(reason) = step {
            break RunEnd::Exit(reason);
        }
        std::mem::swap(&mut x, &mut next);
        w = match next_w(t, w) {
            Some(w) => w,
            None => break RunEnd::Censored,
        };
    };
    (
        RunOutcome {
            exit_time: t,
            total_reward: total,
            end,
        },
        traj,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn sample_next_frequencies() {
        let row = [(0, 0.2), (3, 0.5), (5, 0.3)];
        let mut rng = run_rng(1, 0);
        let mut counts = [0usize; 6];
        for _ in 0..20000 {
            counts[sample_next(&row, &mut rng)] += 1;
        }
        assert_eq!(counts[1] + counts[2] + counts[4], 0);
        assert_relative_eq!(counts[3] as f64 / 20000.0, 0.5, epsilon = 0.02);
        assert_relative_eq!(counts[0] as f64 / 20000.0, 0.2, epsilon = 0.02);
    }

    /// A chain-driven run and the replay of its `disturbance_sequence` are the same run.
    #[test]
    fn replayed_sequence_reproduces_the_chain_run() {
        use crate::test_problems::RandomWalk;
        let rw = RandomWalk::new(6).unwrap();
        let chain = rw.chain();
        let init = InitialDisturbance::Distribution(vec![0.3, 0.7]);
        let cfg = MonteCarloConfig {
            runs: 50,
            seed: 11,
            max_steps: 500,
            record_trajectories: false,
        };
        let ctl = |_: &[f64], _: usize, _: usize| 0;
        let d = Disturbance::Chain {
            chain: &chain,
            initial: &init,
        };
        let mc = simulate(&rw, &ctl, d, &[3.0], &cfg).unwrap();
        let mut differ = 0;
        for (r, want) in mc.runs.iter().enumerate() {
            let seq = disturbance_sequence(&chain, &init, 11, r as u64, 501);
            let (got, _) = run_sequence(&rw, ctl, &seq, &[3.0], 500, false);
            assert_eq!(&got, want, "run {r}");
            differ += usize::from(got.exit_time != mc.runs[0].exit_time);
        }
        // The runs are not all alike (the check above is not vacuous).
        assert!(differ > 0);
    }
}
