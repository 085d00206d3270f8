//! The calibration comparison: every method and set, online on the same training streams.

use super::{markdown, reward, serde_name};
use crate::agent::config::{Algorithm, Calibration, PRESET_ENVS, TrainConfig};
use crate::agent::conformal::{CalibrationSet, OnlineRecord};
use crate::agent::trainer::CalibrationReport;
use crate::experiments::aggregate::{Stats, format_stats, stats};
use crate::experiments::records::RunRecord;
use crate::experiments::{Group, Results};

/// How close online coverage must come to its target, and how rare infinite intervals must be,
/// for a method to meet the calibration experiment's goal in a cell (env, alpha).
const COVERAGE_GOAL: f64 = 0.02;
const INFINITE_GOAL: f64 = 0.01;

/// One method and set of the calibration comparison.
pub(in crate::experiments) type Method = (Calibration, CalibrationSet);

pub(in crate::experiments) fn methods() -> Vec<Method> {
    Calibration::ALL
        .into_iter()
        .flat_map(|c| CalibrationSet::ALL.map(|s| (c, s)))
        .collect()
}

/// The method as the config names it, e.g. "quantile_tracking, fifo".
pub(in crate::experiments) fn method_name((calibration, set): Method) -> String {
    format!("{}, {}", serde_name(&calibration), serde_name(&set))
}

/// A method's online record in each run of a group.
pub(in crate::experiments) fn method_reports(
    records: &[RunRecord],
    method: Method,
) -> Vec<&CalibrationReport> {
    records
        .iter()
        .filter_map(|r| {
            r.result
                .calibrations
                .iter()
                .find(|c| (c.calibration, c.calibration_set) == method)
        })
        .collect()
}

/// Whether one run's record meets the goal at `target`, on the coverage a deployment sees.
fn meets_goal(report: &CalibrationReport, target: f64) -> bool {
    report
        .online
        .coverage_delayed
        .is_some_and(|c| (c - target).abs() <= COVERAGE_GOAL)
        && report.online.infinite_share.unwrap_or(1.0) <= INFINITE_GOAL
}

/// How one method did over a cell's runs.
struct CellRecord<'a> {
    reports: Vec<&'a CalibrationReport>,
    target: f64,
}

impl CellRecord<'_> {
    fn stats(&self, field: fn(&OnlineRecord) -> Option<f64>) -> Option<Stats> {
        stats(self.reports.iter().filter_map(|r| field(&r.online)))
    }

    fn mean(&self, field: fn(&OnlineRecord) -> Option<f64>, decimals: usize) -> String {
        self.stats(field)
            .map_or("-".into(), |s| format!("{:.decimals$}", s.mean))
    }

    /// |mean deployable coverage - target|, infinite without data.
    fn gap(&self) -> f64 {
        self.stats(|o| o.coverage_delayed)
            .map_or(f64::INFINITY, |c| (c.mean - self.target).abs())
    }

    fn infinite_share(&self) -> f64 {
        self.stats(|o| o.infinite_share).map_or(1.0, |s| s.mean)
    }

    fn meets_goal(&self) -> bool {
        self.gap() <= COVERAGE_GOAL && self.infinite_share() <= INFINITE_GOAL
    }

    fn median_width(&self) -> String {
        let mut widths: Vec<f64> = self
            .reports
            .iter()
            .map(|r| r.online.width_median.unwrap_or(f64::INFINITY))
            .collect();
        widths.sort_by(f64::total_cmp);
        match crate::agent::conformal::percentile(&widths, 0.5) {
            None => "-".into(),
            Some(w) if w.is_finite() => format!("{w:.3}"),
            Some(_) => "inf".into(),
        }
    }
}

/// The calibration comparison: first how far each method gets towards the goal over every
/// (env, alpha), then each cell in full, then the training runs' rewards.
pub(super) fn calibration(results: &Results) -> String {
    let cells: Vec<&Group> = results
        .groups
        .iter()
        .filter(|g| !g.records.is_empty())
        .collect();
    let mut goal_rows = Vec::new();
    let mut detail_rows = Vec::new();
    for method in methods() {
        let records: Vec<CellRecord> = cells
            .iter()
            .map(|g| CellRecord {
                reports: method_reports(&g.records, method),
                target: 1.0 - g.records[0].config.alpha,
            })
            .collect();
        let runs: Vec<(&CalibrationReport, f64)> = records
            .iter()
            .flat_map(|c| c.reports.iter().map(|r| (*r, c.target)))
            .collect();
        // Of any single run: how far a rerun at another seed may land.
        let worst_run = |field: fn(&OnlineRecord) -> Option<f64>| {
            runs.iter()
                .map(|(r, target)| field(&r.online).map_or(f64::INFINITY, |c| (c - target).abs()))
                .fold(0.0, f64::max)
        };
        let worst_gap = records.iter().map(CellRecord::gap).fold(0.0, f64::max);
        let worst_infinite = records
            .iter()
            .map(CellRecord::infinite_share)
            .fold(0.0, f64::max);
        goal_rows.push(vec![
            method_name(method),
            format!(
                "{}/{}",
                records.iter().filter(|c| c.meets_goal()).count(),
                records.len()
            ),
            format!(
                "{}/{}",
                runs.iter().filter(|(r, t)| meets_goal(r, *t)).count(),
                runs.len()
            ),
            format!("{:.1}", 100.0 * worst_gap),
            format!("{:.1}", 100.0 * worst_run(|o| o.coverage_delayed)),
            format!("{:.1}", 100.0 * worst_run(|o| o.coverage)),
            format!("{:.2}", 100.0 * worst_infinite),
            runs.iter()
                .filter(|(r, _)| r.online.clamp_binds > 0)
                .count()
                .to_string(),
        ]);
        for (g, c) in cells.iter().zip(&records) {
            detail_rows.push(vec![
                g.env.clone(),
                format!("{:.2}", c.target),
                method_name(method),
                format_stats(c.stats(|o| o.coverage_delayed), 3),
                format_stats(c.stats(|o| o.coverage), 3),
                c.mean(|o| o.coverage_median, 3),
                format!(
                    "{} – {}",
                    c.mean(|o| o.coverage_q25, 3),
                    c.mean(|o| o.coverage_q75, 3)
                ),
                c.stats(|o| o.infinite_share)
                    .map_or("-".into(), |i| format!("{:.2}", 100.0 * i.mean)),
                c.median_width(),
                c.mean(|o| Some(o.rollouts as f64), 0),
                c.reports
                    .iter()
                    .map(|r| r.online.clamp_binds)
                    .sum::<u64>()
                    .to_string(),
                format!(
                    "{}/{}",
                    c.reports.iter().filter(|r| meets_goal(r, c.target)).count(),
                    c.reports.len()
                ),
            ]);
        }
    }
    // Cells env-major, as the runs were planned; the loop above went method-major.
    detail_rows.sort_by_key(|row| {
        let env = PRESET_ENVS
            .iter()
            .position(|e| *e == row[0])
            .unwrap_or(usize::MAX);
        (env, row[1].clone())
    });
    let rewards: Vec<Vec<String>> = cells
        .iter()
        .map(|g| {
            vec![
                g.env.clone(),
                format!("{}", g.records[0].config.alpha),
                format_stats(reward(&g.records), 1),
                g.records.len().to_string(),
            ]
        })
        .collect();
    format!(
        "## How far each method gets\n\nGoal in a cell (env, alpha): mean deployable coverage \
         over seeds within ±{:.0} points of 1 - alpha, and at most {:.0}% of intervals infinite. \
         Deployable: every tuple against the q in force when its rollout began, since a \
         lambda-return is known only at its rollout's end. The per-tuple methods (aci, \
         quantile_tracking) also have a sequential coverage, each tuple against the q that the \
         targets before it left; those targets overlap its own, so it meets 1 - alpha by \
         construction (agent::conformal::CalibrationMode) and is shown, not ranked. Their \
         per-rollout variants (aci_per_rollout, quantile_tracking_per_rollout) step once per \
         rollout on its deployable miscoverage, as the tracked window does. Step sizes: chosen \
         on seeds 100-101 (`cp-ppo reproduce calibration_tuning`). Clamp binds: steps at which \
         the clamp of the tracked window's factor or of quantile tracking's q bound; a \
         method's long-run bound holds only in a run without any.\n\n{}\n\
         ## Every cell\n\nThe per-rollout median and IQR, and the infinite share, are of the \
         sequential intervals (the same as the deployable ones for the methods that move only \
         between rollouts).\n\n{}\n## The training runs\n\n{}",
        100.0 * COVERAGE_GOAL,
        100.0 * INFINITE_GOAL,
        markdown(
            &[
                "method, set",
                "cells meeting the goal",
                "runs meeting it",
                "worst cell's gap (points)",
                "worst run's gap (points)",
                "worst run's sequential gap (points)",
                "worst cell's infinite share (%)",
                "runs whose clamp bound",
            ],
            &goal_rows
        ),
        markdown(
            &[
                "env",
                "target",
                "method, set",
                "coverage, deployable",
                "coverage, sequential",
                "per-rollout median",
                "per-rollout IQR",
                "infinite (%)",
                "median width",
                "rollouts counted",
                "clamp binds",
                "seeds meeting the goal",
            ],
            &detail_rows
        ),
        markdown(&["env", "alpha", "Reward", "seeds"], &rewards),
    )
}

/// How one step size of one method did over the tuning runs, both sets pooled.
struct Candidate<'a> {
    step: f64,
    /// Each run's report of the method on each set, with the run's target.
    runs: Vec<(&'a CalibrationReport, f64)>,
}

impl Candidate<'_> {
    fn gaps(&self) -> impl Iterator<Item = f64> + '_ {
        self.runs.iter().map(|(r, target)| {
            r.online
                .coverage_delayed
                .map_or(f64::INFINITY, |c| (c - target).abs())
        })
    }

    fn mean_gap(&self) -> f64 {
        self.gaps().sum::<f64>() / self.runs.len().max(1) as f64
    }

    fn infinite_share(&self) -> f64 {
        let shares = self
            .runs
            .iter()
            .map(|(r, _)| r.online.infinite_share.unwrap_or(1.0));
        shares.sum::<f64>() / self.runs.len().max(1) as f64
    }

    /// The median over runs and sets of each one's median width; infinite when most are.
    fn median_width(&self) -> Option<f64> {
        let mut widths: Vec<f64> = self
            .runs
            .iter()
            .map(|(r, _)| r.online.width_median.unwrap_or(f64::INFINITY))
            .collect();
        widths.sort_by(f64::total_cmp);
        crate::agent::conformal::percentile(&widths, 0.5)
    }

    /// Runs (and sets) that meet the experiment's goal with this step.
    fn meeting_goal(&self) -> usize {
        self.runs
            .iter()
            .filter(|(r, target)| meets_goal(r, *target))
            .count()
    }
}

/// The step of a method that meets the experiment's goal (deployable coverage within 2 points,
/// at most 1% infinite intervals) in the most runs, the narrower median width among equals: the
/// index into `candidates`. The goal is what the comparison ranks on, so the step is chosen on
/// it (the gap alone would reward a method for intervals that are infinite); once intervals
/// cover as asked, the narrower are the better (a larger step buys a smaller gap with width).
fn chosen(candidates: &[Candidate]) -> Option<usize> {
    let width = |c: &Candidate| c.median_width().unwrap_or(f64::INFINITY);
    (0..candidates.len()).min_by(|&a, &b| {
        let (a, b) = (&candidates[a], &candidates[b]);
        b.meeting_goal()
            .cmp(&a.meeting_goal())
            .then(width(a).total_cmp(&width(b)))
    })
}

/// Each step tried of `calibration` in the tuning runs, in the variants' order.
fn candidates(results: &Results, calibration: Calibration) -> Vec<Candidate<'_>> {
    results
        .experiment
        .variants()
        .iter()
        .filter_map(|variant| {
            let records: Vec<&RunRecord> = results
                .groups
                .iter()
                .filter(|g| g.variant.key == variant.key)
                .flat_map(|g| &g.records)
                .collect();
            let step = records.first()?.config.calibration_step(calibration)?;
            let runs = records
                .iter()
                .flat_map(|r| {
                    let target = 1.0 - r.config.alpha;
                    r.result
                        .calibrations
                        .iter()
                        .filter(|c| c.calibration == calibration)
                        .map(move |c| (c, target))
                })
                .collect();
            Some(Candidate { step, runs })
        })
        .collect()
}

/// One method's tuning: every step tried, and the one chosen.
struct Tuned<'a> {
    calibration: Calibration,
    candidates: Vec<Candidate<'a>>,
    chosen: Option<usize>,
}

impl Tuned<'_> {
    fn step(&self) -> Option<f64> {
        self.chosen.map(|i| self.candidates[i].step)
    }
}

/// The tuning of each method that has a step size.
fn tuned(results: &Results) -> Vec<Tuned<'_>> {
    Calibration::ALL
        .into_iter()
        .filter(|&c| c != Calibration::Window)
        .map(|calibration| {
            let candidates = candidates(results, calibration);
            let chosen = chosen(&candidates);
            Tuned {
                calibration,
                candidates,
                chosen,
            }
        })
        .collect()
}

/// The tuning of the step sizes: each method at each step tried, on every env and seed and
/// both sets, and the step chosen beside the config's default.
pub(super) fn tuning(results: &Results) -> String {
    let defaults = TrainConfig::preset(PRESET_ENVS[0], Algorithm::CpPpo)
        .expect("every preset env has a preset");
    let tuned = tuned(results);
    let mut rows = Vec::new();
    for method in &tuned {
        for (i, c) in method.candidates.iter().enumerate() {
            rows.push(vec![
                serde_name(&method.calibration),
                format!("{}", c.step),
                c.runs.len().to_string(),
                format!("{:.2}", 100.0 * c.mean_gap()),
                format!("{:.2}", 100.0 * c.gaps().fold(0.0, f64::max)),
                format!("{:.2}", 100.0 * c.infinite_share()),
                c.meeting_goal().to_string(),
                c.median_width().map_or("-".into(), |w| format!("{w:.3}")),
                c.runs
                    .iter()
                    .map(|(r, _)| r.online.clamp_binds)
                    .sum::<u64>()
                    .to_string(),
                if method.chosen == Some(i) {
                    "chosen"
                } else {
                    ""
                }
                .into(),
            ]);
        }
    }
    let choices: Vec<Vec<String>> = tuned
        .iter()
        .map(|method| {
            vec![
                serde_name(&method.calibration),
                method.step().map_or("-".into(), |s| format!("{s}")),
                defaults
                    .calibration_step(method.calibration)
                    .map_or("-".into(), |s| format!("{s}")),
            ]
        })
        .collect();
    format!(
        "Each run trains with the window (so every step size is scored on the same stream) and \
         scores every method and set on it (`compare_calibrations`); a variant sets every \
         method's step at once. Gap: |deployable coverage - target| of each run and set, in \
         points, its mean over the {} runs x 2 sets of a row and their worst. Chosen: the step \
         meeting the comparison's goal (a gap of at most {:.0} points, at most {:.0}% of the \
         intervals infinite) in the most runs and sets, the narrower median width among \
         equals.\n\n{}\n\
         ## The steps chosen and the defaults\n\n{}",
        results
            .groups
            .iter()
            .map(|g| g.records.len())
            .sum::<usize>()
            / results.experiment.variants().len().max(1),
        100.0 * COVERAGE_GOAL,
        100.0 * INFINITE_GOAL,
        markdown(
            &[
                "method",
                "step",
                "runs x sets",
                "mean gap (points)",
                "worst gap (points)",
                "infinite (%)",
                "meeting the goal",
                "median width",
                "clamp binds",
                "",
            ],
            &rows
        ),
        markdown(&["method", "chosen step", "config default"], &choices),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_goal_is_met_on_the_deployable_coverage_with_few_infinite_intervals() {
        let report = |sequential: f64, delayed: f64, infinite: f64| CalibrationReport {
            calibration: Calibration::Aci,
            calibration_set: CalibrationSet::Fifo,
            online: OnlineRecord {
                coverage: Some(sequential),
                coverage_delayed: Some(delayed),
                infinite_share: Some(infinite),
                ..OnlineRecord::default()
            },
        };
        assert!(meets_goal(&report(0.90, 0.885, 0.0), 0.9));
        assert!(
            !meets_goal(&report(0.90, 0.85, 0.0), 0.9),
            "the sequential number does not count"
        );
        assert!(
            !meets_goal(&report(0.90, 0.90, 0.02), 0.9),
            "too many infinite intervals"
        );
    }

    #[test]
    fn the_chosen_step_meets_the_goal_in_the_most_runs() {
        let report = |delayed: f64, infinite: f64, width: f64| CalibrationReport {
            calibration: Calibration::Aci,
            calibration_set: CalibrationSet::Fifo,
            online: OnlineRecord {
                coverage_delayed: Some(delayed),
                infinite_share: Some(infinite),
                width_median: Some(width),
                ..OnlineRecord::default()
            },
        };
        let (off, near, exact, infinite) = (
            report(0.85, 0.0, 1.0),
            report(0.885, 0.0, 2.0),
            report(0.895, 0.0, 1.5),
            report(0.90, 0.2, 1.0),
        );
        fn candidate<'a>(step: f64, runs: Vec<&'a CalibrationReport>) -> Candidate<'a> {
            Candidate {
                step,
                runs: runs.into_iter().map(|r| (r, 0.9)).collect(),
            }
        }
        let candidates = [
            candidate(0.1, vec![&exact, &off]),
            candidate(0.2, vec![&near, &near]),
            candidate(0.3, vec![&infinite, &infinite]),
            candidate(0.4, vec![&exact, &exact]),
        ];
        assert_eq!(
            chosen(&candidates[..3]),
            Some(1),
            "two runs meet the goal, not one"
        );
        assert_eq!(chosen(&candidates), Some(3), "as many, and narrower");
        assert_eq!(
            chosen(&candidates[2..3]),
            Some(0),
            "exact only by infinite intervals, yet the one there is"
        );
        assert_eq!(chosen(&[]), None);
    }

    /// The presets' step sizes are the ones the committed tuning chose.
    #[test]
    fn the_default_steps_are_the_committed_tunings_choices() {
        use crate::experiments::{Experiment, plan};
        let experiment = Experiment::CalibrationTuning;
        let runs = plan::plan(experiment, experiment.default_seeds(), None).unwrap();
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/calibration_tuning");
        let results = Results::load(experiment, &dir, &runs).unwrap();
        assert_eq!(
            results
                .groups
                .iter()
                .map(|g| g.records.len())
                .sum::<usize>(),
            runs.len(),
            "every tuning run is committed"
        );
        let preset = TrainConfig::preset("Pendulum-v1", Algorithm::CpPpo).unwrap();
        for method in tuned(&results) {
            let (calibration, step) = (method.calibration, method.step());
            assert_eq!(
                step,
                preset.calibration_step(calibration),
                "{calibration:?}"
            );
        }
    }
}
