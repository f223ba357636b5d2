//! Progress of long solves: a bar on a terminal (iteration, residual, rate), plain lines
//! otherwise. The library stays silent; it reports through [`sdcoc::solver::Observer`].

use indicatif::{ProgressBar, ProgressStyle};
use sdcoc::solver::{IterationRecord, Observer};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Draws the progress of a value iteration on standard error.
pub struct SolveProgress {
    bar: Option<ProgressBar>,
    label: String,
    started: Instant,
    last_line: Instant,
    quiet: bool,
}

impl SolveProgress {
    /// A progress display labelled `label`; `quiet` prints nothing.
    pub fn new(label: &str, quiet: bool) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new_spinner();
            b.set_style(
                ProgressStyle::with_template("{spinner} {prefix} {msg} [{elapsed_precise}]")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            b.set_prefix(label.to_string());
            b.enable_steady_tick(Duration::from_millis(120));
            b
        });
        Self {
            bar,
            label: label.to_string(),
            started: Instant::now(),
            last_line: Instant::now(),
            quiet,
        }
    }

    /// Clears the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Observer for SolveProgress {
    fn observe(&mut self, r: &IterationRecord) {
        if self.quiet {
            return;
        }
        let elapsed = self.started.elapsed().as_secs_f64().max(1e-9);
        let rate = r.iteration as f64 / elapsed;
        let msg = format!(
            "iteration {} residual {:.3e} ({:.0} it/s)",
            r.iteration, r.residual, rate
        );
        match &self.bar {
            Some(b) => b.set_message(msg),
            None => {
                if r.iteration == 1 || self.last_line.elapsed() >= Duration::from_secs(5) {
                    eprintln!("{}: {msg}", self.label);
                    self.last_line = Instant::now();
                }
            }
        }
    }
}
