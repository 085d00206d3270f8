//! Runs a plan on `jobs` std threads, skipping the runs `runs.jsonl` already holds, with a
//! progress bar over env steps (so its ETA weighs long runs as long).

use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use indicatif::{HumanDuration, ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::ExperimentError;
use super::plan::{CERTIFIED_ALPHAS, RunSpec};
use super::records::{
    CertifiedRun, CurvePoint, RunRecord, append_record, load_records, open_runs_for_append,
    runs_path, write_curve,
};
use crate::agent::certify::{CertifiedPolicy, CertifyOptions, FrozenPolicy};
use crate::agent::config::TrainConfig;
use crate::agent::stop::StopSignal;
use crate::agent::trainer::{MetricPoint, Observer, Outcome, Trainer};

/// What a call to [`run_plan`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunReport {
    /// Runs trained now.
    pub ran: usize,
    /// Runs found finished in `runs.jsonl` and not redone.
    pub skipped: usize,
    /// Runs that failed: id and error. The other runs go on.
    pub failed: Vec<(String, String)>,
    /// Runs of the plan left untrained (`reproduce --no-train`).
    pub untrained: usize,
}

/// Env steps a run really does: whole rollouts, as the trainer (and SB3) rounds up.
fn run_steps(config: &TrainConfig) -> u64 {
    let rollout = config.rollout_size() as u64;
    config.total_steps.div_ceil(rollout) * rollout
}

/// Whether a finished run with `recorded` is the run `spec` asks for: the same config, where
/// the certification's episode counts and policies matter only to a run that certifies (the
/// presets' counts changed after Table 3's runs, which certify nothing), and a calibration's
/// step size only to a run that calibrates with it or compares it (so a tuned default does not
/// orphan the runs of the other calibrations).
fn same_run(recorded: &TrainConfig, spec: &RunSpec) -> bool {
    let training = |c: &TrainConfig| TrainConfig {
        certify_episodes: 0,
        certify_test_episodes: 0,
        certify_greedy: false,
        ..c.clone()
    };
    let used = |c: TrainConfig| c.without_unused_calibration_steps();
    if spec.certify {
        used(recorded.clone()) == used(spec.config.clone())
    } else {
        used(training(recorded)) == used(training(&spec.config))
    }
}

/// What of `plan` is finished in `dir` and what is still to train (returned); trains nothing.
pub fn survey<'p>(
    dir: &Path,
    plan: &'p [RunSpec],
) -> Result<(RunReport, Vec<&'p RunSpec>), ExperimentError> {
    std::fs::create_dir_all(dir.join("curves")).map_err(|source| ExperimentError::Io {
        path: dir.join("curves"),
        source,
    })?;
    let done = load_records(dir)?;
    let mut report = RunReport::default();
    let mut pending = Vec::new();
    for spec in plan {
        if let Some(record) = done.iter().find(|r| r.id == spec.id) {
            if !same_run(&record.config, spec) {
                return Err(ExperimentError::Mismatch {
                    id: spec.id.clone(),
                    path: runs_path(dir),
                });
            }
            report.skipped += 1;
        } else {
            pending.push(spec);
        }
    }
    Ok((report, pending))
}

/// Trains every run of `plan` that is not finished in `dir`, `jobs` at a time.
///
/// A finished run whose stored config differs from the planned one is an error rather than a
/// skip: mixing, say, a smoke run's 2048 steps into a full table would be silent nonsense.
pub fn run_plan(
    dir: &Path,
    plan: &[RunSpec],
    jobs: usize,
    show_bar: bool,
) -> Result<RunReport, ExperimentError> {
    let (mut report, pending) = survey(dir, plan)?;
    let total_steps: u64 = pending.iter().map(|s| run_steps(&s.config)).sum();
    let bar = ProgressBar::with_draw_target(
        Some(total_steps),
        if show_bar {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} steps  {msg}  [{elapsed_precise} < {eta}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let runs_file = Mutex::new(open_runs_for_append(dir)?);
    let failed = Mutex::new(Vec::new());
    let worker = || {
        while let Some(spec) = pending.get(next.fetch_add(1, Ordering::Relaxed)) {
            let mut observer = CurveObserver {
                points: Vec::new(),
                bar: &bar,
                last_step: 0,
            };
            let outcome = execute(dir, spec, &mut observer).and_then(|record| {
                let mut file = runs_file.lock().unwrap_or_else(|e| e.into_inner());
                append_record(&mut file, &runs_path(dir), &record)?;
                Ok(record)
            });
            // A failed run still counts its steps, so the ETA stays honest.
            bar.inc(run_steps(&spec.config).saturating_sub(observer.last_step));
            let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
            bar.set_message(format!("{n}/{} runs", pending.len()));
            let line = match &outcome {
                Ok(r) => format!(
                    "final reward {:.1}{}, {:.1} s",
                    r.result.final_reward,
                    r.result
                        .coverage_online
                        .map_or(String::new(), |c| format!(", coverage online {c:.3}")),
                    r.result.wall_seconds
                ),
                Err(e) => format!("FAILED: {e}"),
            };
            // Read before `suspend`, which holds the bar's lock that `eta` takes.
            let eta = HumanDuration(bar.eta());
            let line = format!("[{n}/{}] {}: {line} (ETA {eta})", pending.len(), spec.id);
            bar.suspend(|| eprintln!("{line}"));
            if let Err(e) = outcome {
                let mut failed = failed.lock().unwrap_or_else(|e| e.into_inner());
                failed.push((spec.id.clone(), e.to_string()));
            }
        }
    };
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, pending.len().max(1)) {
            scope.spawn(worker);
        }
    });
    bar.finish_and_clear();
    report.failed = failed.into_inner().unwrap_or_else(|e| e.into_inner());
    report.ran = finished.into_inner() - report.failed.len();
    Ok(report)
}

/// One run: train, then write its curve (before its record, see [`super::records`]).
fn execute(
    dir: &Path,
    spec: &RunSpec,
    observer: &mut CurveObserver<'_>,
) -> Result<RunRecord, ExperimentError> {
    let run_error = |message: String| ExperimentError::Run {
        id: spec.id.clone(),
        message,
    };
    let mut trainer = Trainer::new(spec.config.clone()).map_err(|e| run_error(e.to_string()))?;
    // Never raised: an interrupted experiment simply redoes its unfinished runs.
    let result = match trainer.run(observer, &StopSignal::default()) {
        Ok(Outcome::Finished(result)) => result,
        Ok(Outcome::Stopped | Outcome::Abandoned) => return Err(run_error("stopped".into())),
        Err(e) => return Err(run_error(e.to_string())),
    };
    let (certification, certification_greedy) = if spec.certify {
        let sampled = certify_final(&trainer, CertifiedPolicy::Sampled).map_err(run_error)?;
        let greedy = trainer
            .config()
            .certify_greedy
            .then(|| certify_final(&trainer, CertifiedPolicy::Greedy))
            .transpose()
            .map_err(run_error)?;
        (Some(sampled), greedy)
    } else {
        (None, None)
    };
    write_curve(dir, &spec.id, &observer.points)?;
    Ok(RunRecord {
        id: spec.id.clone(),
        variant: spec.variant.clone(),
        result: *result,
        config: spec.config.clone(),
        certification,
        certification_greedy,
    })
}

/// A certification a service job takes of its final checkpoint, of `policy`, on this run's
/// thread.
fn certify_final(trainer: &Trainer, policy: CertifiedPolicy) -> Result<CertifiedRun, String> {
    let options = CertifyOptions {
        policy,
        ..CertifyOptions::of_run(trainer.config()).ok_or("certify_episodes is 0")?
    };
    let policy = trainer
        .checkpoint()
        .and_then(|c| FrozenPolicy::from_checkpoint(&c))
        .map_err(|e| e.to_string())?;
    let certification = policy
        .certify(&options, 1, &StopSignal::default(), &|_| {})
        .map_err(|e| e.to_string())?
        .ok_or("certification cancelled")?;
    Ok(CertifiedRun::new(&certification, CERTIFIED_ALPHAS))
}

/// Keeps the run's curve and moves the shared bar.
struct CurveObserver<'a> {
    points: Vec<CurvePoint>,
    bar: &'a ProgressBar,
    last_step: u64,
}

impl Observer for CurveObserver<'_> {
    fn metric(&mut self, point: &MetricPoint) {
        self.bar.inc(point.step.saturating_sub(self.last_step));
        self.last_step = point.step;
        self.points.push(CurvePoint::from(point));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::config::{Algorithm, ConfigOverrides};

    /// One 64-step rollout and one evaluation episode: well under a second.
    fn tiny(seed: u64, env: &str) -> RunSpec {
        let config = ConfigOverrides {
            env: Some(env.into()),
            algorithm: Some(Algorithm::CpPpo),
            seed: Some(seed),
            total_steps: Some(64),
            n_steps: Some(64),
            n_envs: Some(1),
            batch_size: Some(32),
            n_epochs: Some(1),
            n_min: Some(10),
            n_update: Some(1),
            n_evaluations: Some(1),
            eval_episodes: Some(1),
            ..Default::default()
        }
        .resolve()
        .unwrap();
        RunSpec {
            id: format!("{env}.tiny.s{seed}"),
            variant: "tiny".into(),
            config,
            certify: false,
        }
    }

    #[test]
    fn a_finished_run_is_not_redone() {
        let dir = tempfile::tempdir().unwrap();
        let plan = vec![tiny(0, "CartPole-v1"), tiny(1, "CartPole-v1")];
        let first = run_plan(dir.path(), &plan, 2, false).unwrap();
        assert_eq!((first.ran, first.skipped), (2, 0));
        let records = load_records(dir.path()).unwrap();
        assert_eq!(records.len(), 2);
        // An interruption that lost the second run: its line goes, and half a line is left.
        let kept = records.iter().find(|r| r.id == plan[0].id).unwrap().clone();
        let text = format!(
            "{}\n{{\"id\": \"torn",
            serde_json::to_string(&kept).unwrap()
        );
        std::fs::write(runs_path(dir.path()), text).unwrap();
        let second = run_plan(dir.path(), &plan, 2, false).unwrap();
        assert_eq!((second.ran, second.skipped), (1, 1));
        let after = load_records(dir.path()).unwrap();
        assert_eq!(after.len(), 2);
        assert_eq!(
            after[0], kept,
            "the finished run is kept as it was, not retrained"
        );
        assert_eq!(after[1].id, plan[1].id);
        let third = run_plan(dir.path(), &plan, 1, false).unwrap();
        assert_eq!((third.ran, third.skipped), (0, 2));
    }

    #[test]
    fn a_changed_config_is_refused_rather_than_mixed() {
        let dir = tempfile::tempdir().unwrap();
        let mut plan = vec![tiny(0, "CartPole-v1")];
        run_plan(dir.path(), &plan, 1, false).unwrap();
        // The certification's counts are no part of a run that does not certify ...
        plan[0].config.certify_episodes += 7;
        assert_eq!(run_plan(dir.path(), &plan, 1, false).unwrap().skipped, 1);
        // ... but of one that does, and the training's fields of every run.
        plan[0].certify = true;
        let err = run_plan(dir.path(), &plan, 1, false).unwrap_err();
        assert!(matches!(err, ExperimentError::Mismatch { .. }), "{err}");
        plan[0].certify = false;
        plan[0].config.total_steps = 128;
        let err = run_plan(dir.path(), &plan, 1, false).unwrap_err();
        assert!(matches!(err, ExperimentError::Mismatch { .. }), "{err}");
    }

    #[test]
    fn box2d_and_classic_runs_train_side_by_side() {
        let dir = tempfile::tempdir().unwrap();
        let plan = vec![tiny(0, "LunarLander-v3"), tiny(0, "CartPole-v1")];
        let report = run_plan(dir.path(), &plan, 1, false).unwrap();
        assert_eq!((report.ran, report.failed.len()), (2, 0));
    }
}
