//! The study's summaries: the percentile policy's choice among a case's policies, the summary
//! rows over the cases, and the markdown table.

use super::{Case, StartResult, Study, StudyConfig, SummaryRow, Variant};

/// The [`Variant::Percentile`] case of one chain from its other cases (`candidates`, each with
/// its posterior quantiles): per start, a copy of the candidate's result with the largest
/// finite [`StartResult::posterior_low_s`] (the first of equals), whose promise is that
/// quantile. The nominal candidate's quantile is over the posterior of the counts alone, the
/// others' over that of the counts and the study's prior (the same draws for those).
pub(super) fn percentile_case(candidates: &[Case]) -> Case {
    let first = &candidates[0];
    let starts = (0..first.starts.len())
        .map(|s| {
            let low = |c: &Case| c.starts[s].posterior_low_s.filter(|x| x.is_finite());
            let best = candidates
                .iter()
                .filter_map(|c| low(c).map(|x| (c, x)))
                .fold(None::<(&Case, f64)>, |best, (c, x)| match best {
                    Some((b, y)) if y >= x => Some((b, y)),
                    _ => Some((c, x)),
                })
                .map_or(first, |(c, _)| c);
            let mut r = best.starts[s].clone();
            // Without a finite quantile (no candidate has one: the first is taken) the
            // candidate's own promise and bound stand.
            if let Some(low) = r.posterior_low_s.filter(|x| x.is_finite()) {
                r.bound_s = None;
                r.promise_s = low;
                r.covered = low <= r.flown_ci95_s[0];
            }
            r.chosen = Some(best.variant);
            r
        })
        .collect();
    Case {
        variant: Variant::Percentile,
        solve_seconds: 0.0,
        sweeps: 0.0,
        converged: candidates.iter().all(|c| c.converged),
        starts,
        ..first.clone()
    }
}

pub(super) fn summarize(cases: &[Case], study: &StudyConfig) -> Vec<SummaryRow> {
    let mut rows = Vec::new();
    for &amount in &study.amounts {
        let of_amount: Vec<f64> = cases
            .iter()
            .filter(|c| c.amount == amount)
            .map(|c| c.minutes)
            .collect();
        let minutes = of_amount.iter().sum::<f64>() / of_amount.len().max(1) as f64;
        for &variant in &study.variants {
            for (s, &soc) in study.starts.iter().enumerate() {
                let of: Vec<&StartResult> = cases
                    .iter()
                    .filter(|c| c.amount == amount && c.variant == variant)
                    .map(|c| &c.starts[s])
                    .collect();
                let first = cases
                    .iter()
                    .find(|c| c.amount == amount && c.variant == variant && c.resample.is_none())
                    .map_or(f64::NAN, |c| c.starts[s].loss);
                let k = of.len().max(1) as f64;
                rows.push(SummaryRow {
                    amount,
                    minutes,
                    variant,
                    soc0: soc,
                    cases: of.len(),
                    loss_first: first,
                    loss_mean: of.iter().map(|r| r.loss).sum::<f64>() / k,
                    loss_range: [
                        of.iter().map(|r| r.loss).fold(f64::INFINITY, f64::min),
                        of.iter().map(|r| r.loss).fold(f64::NEG_INFINITY, f64::max),
                    ],
                    overpromise_mean_s: of
                        .iter()
                        .map(|r| r.promise_s - r.flown_mean_s)
                        .sum::<f64>()
                        / k,
                    coverage: of.iter().filter(|r| r.covered).count() as f64 / k,
                    posterior_coverage: {
                        let c: Vec<bool> = of.iter().filter_map(|r| r.posterior_covered).collect();
                        (!c.is_empty())
                            .then(|| c.iter().filter(|&&x| x).count() as f64 / c.len() as f64)
                    },
                    replay_loss_mean: {
                        let r: Vec<f64> = of.iter().filter_map(|r| r.replay_loss).collect();
                        (!r.is_empty()).then(|| r.iter().sum::<f64>() / r.len() as f64)
                    },
                });
            }
        }
    }
    rows
}

/// The summary as a markdown table.
pub fn markdown(study: &Study) -> String {
    let mut s = format!(
        "| blocks | minutes | policy | SOC_0 | cases | loss (first blocks) | mean loss | loss range | promise - flight [s] | promise covers | posterior {:.0}% bound covers | held-out replay loss |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        100.0 * (1.0 - study.config.confidence)
    );
    let pct = |x: Option<f64>, digits: usize| {
        x.map_or("-".to_string(), |l| format!("{:.*}%", digits, 100.0 * l))
    };
    for r in &study.summary {
        s.push_str(&format!(
            "| {} | {:.1} | {} | {} | {} | {:.1}% | {:.1}% | [{:.1}%, {:.1}%] | {:.0} | {:.0}% | {} | {} |\n",
            r.amount,
            r.minutes,
            r.variant.label(),
            r.soc0,
            r.cases,
            100.0 * r.loss_first,
            100.0 * r.loss_mean,
            100.0 * r.loss_range[0],
            100.0 * r.loss_range[1],
            r.overpromise_mean_s,
            100.0 * r.coverage,
            pct(r.posterior_coverage, 0),
            pct(r.replay_loss_mean, 1),
        ));
    }
    let chosen: Vec<&Case> = study
        .cases
        .iter()
        .filter(|c| c.variant == Variant::Percentile)
        .collect();
    if !chosen.is_empty() {
        s.push_str("\nThe percentile policy's choice (the policy with the largest posterior bound) per case and start:\n\n| blocks | case |");
        for soc in &study.config.starts {
            s.push_str(&format!(" SOC_0 {soc} |"));
        }
        s.push_str(&format!(
            "\n|---|---|{}\n",
            "---|".repeat(study.config.starts.len())
        ));
        for c in chosen {
            let case = c
                .resample
                .map_or("first".to_string(), |r| format!("resample {r}"));
            s.push_str(&format!("| {} | {case} |", c.amount));
            for r in &c.starts {
                s.push_str(&format!(" {} |", r.chosen.map_or("-", Variant::label)));
            }
            s.push('\n');
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn start(promise: f64, bound: Option<f64>, low: Option<f64>) -> StartResult {
        StartResult {
            soc0: 0.5,
            predicted_s: promise,
            bound_s: bound,
            promise_s: promise,
            flown_mean_s: 1000.0,
            flown_ci95_s: [950.0, 1050.0],
            full_mean_s: 1010.0,
            loss: 0.01,
            loss_ci95: [0.0, 0.02],
            covered: promise <= 950.0,
            replay_mean_s: None,
            replay_full_mean_s: None,
            replay_loss: None,
            posterior_low_s: low,
            posterior_covered: low.map(|x| x <= 950.0),
            chosen: None,
        }
    }

    fn case(variant: Variant, starts: Vec<StartResult>) -> Case {
        Case {
            amount: 3,
            resample: None,
            blocks: vec![0, 1, 2],
            samples: 100,
            minutes: 1.0,
            variant,
            states: 10,
            solve_seconds: 1.0,
            sweeps: 1.0,
            converged: true,
            starts,
        }
    }

    #[test]
    fn the_largest_finite_quantile_is_chosen_per_start() {
        let nominal = case(
            Variant::Nominal,
            vec![
                start(1100.0, None, Some(900.0)),
                start(1100.0, None, Some(f64::NAN)),
            ],
        );
        let prior = case(
            Variant::Prior,
            vec![
                start(1050.0, None, Some(920.0)),
                start(1050.0, None, Some(800.0)),
            ],
        );
        let p = percentile_case(&[nominal, prior]);
        assert_eq!(p.variant, Variant::Percentile);
        assert_eq!(p.starts[0].chosen, Some(Variant::Prior));
        assert_eq!(p.starts[0].promise_s, 920.0);
        assert!(p.starts[0].covered);
        // The nominal quantile is not finite: the prior one is the only candidate.
        assert_eq!(p.starts[1].chosen, Some(Variant::Prior));
        assert_eq!(p.starts[1].promise_s, 800.0);
    }

    #[test]
    fn without_a_finite_quantile_the_first_candidate_keeps_its_promise() {
        let robust = case(
            Variant::Robust,
            vec![start(700.0, Some(700.0), Some(f64::NAN))],
        );
        let nominal = case(Variant::Nominal, vec![start(1100.0, None, None)]);
        let p = percentile_case(&[robust, nominal]);
        let r = &p.starts[0];
        assert_eq!(r.chosen, Some(Variant::Robust));
        assert_eq!(r.promise_s, 700.0);
        assert_eq!(r.bound_s, Some(700.0));
        assert!(r.covered);
    }
}
