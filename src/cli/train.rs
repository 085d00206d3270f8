//! `cp-ppo train`: one run on one env with the paper's preset, printed as it goes.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use indicatif::ProgressBar;

use cp_ppo::agent::checkpoint::Checkpoint;
use cp_ppo::agent::config::{Algorithm, BackendKind, Calibration, ConfigOverrides};
use cp_ppo::agent::conformal::CalibrationSet;
use cp_ppo::agent::eval::Evaluation;
use cp_ppo::agent::stop::StopSignal;
use cp_ppo::agent::trainer::{MetricPoint, Observer, Outcome, Trainer};
use cp_ppo::env::EnvOptions;

use super::{CliResult, parse_env_options, progress_bar, serde_name, write_file};

#[derive(Args)]
pub(super) struct TrainArgs {
    /// Environment id, e.g. CartPole-v1 (or "env" in --config).
    #[arg(long)]
    env: Option<String>,
    /// Keyword arguments of gymnasium.make as JSON, e.g. '{"continuous": true}'.
    #[arg(long, value_parser = parse_env_options)]
    env_options: Option<EnvOptions>,
    /// ppo or cp-ppo [default: "algorithm" in --config, else cp-ppo].
    #[arg(long)]
    algo: Option<Algorithm>,
    #[arg(long)]
    seed: Option<u64>,
    #[arg(long)]
    total_steps: Option<u64>,
    /// Miscoverage rate in (0, 1).
    #[arg(long)]
    alpha: Option<f64>,
    /// Adaptive entropy scale lambda (eq. 6).
    #[arg(long)]
    lambda: Option<f64>,
    /// Calibration window size N_cal.
    #[arg(long)]
    n_cal: Option<usize>,
    /// How q-hat follows the stream: window (the paper), aci, quantile_tracking, tracked_window,
    /// aci_per_rollout or quantile_tracking_per_rollout.
    #[arg(long, value_parser = serde_name::<Calibration>)]
    calibration: Option<Calibration>,
    /// The calibration set: fifo (the paper's newest N_cal tuples) or spread (over the rollout).
    #[arg(long, value_parser = serde_name::<CalibrationSet>)]
    calibration_set: Option<CalibrationSet>,
    /// JSON file with further overrides of any config field (SB3 names), e.g. {"n_envs": 8}.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Backend running the networks: flex or ndarray.
    #[arg(long, value_parser = serde_name::<BackendKind>)]
    backend: Option<BackendKind>,
    /// Continue from a checkpoint file written by --out (its config wins).
    #[arg(long, conflicts_with = "config")]
    resume: Option<PathBuf>,
    /// Directory for metrics.jsonl, summary.json, config.json and the final checkpoint.
    #[arg(long)]
    out: Option<PathBuf>,
    /// One JSON line per evaluation, then a summary line, on stdout.
    #[arg(long)]
    json: bool,
}

pub(super) fn train(args: TrainArgs) -> CliResult {
    let mut trainer = match &args.resume {
        Some(path) => {
            let bytes =
                std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let checkpoint = Checkpoint::from_bytes(&bytes).map_err(|e| e.to_string())?;
            Trainer::resume(&checkpoint).map_err(|e| e.to_string())?
        }
        None => Trainer::new(overrides(&args)?.resolve().map_err(|e| e.to_string())?)
            .map_err(|e| e.to_string())?,
    };
    let out = args.out.as_deref();
    if let Some(dir) = out {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let config = serde_json::to_string_pretty(trainer.config()).map_err(|e| e.to_string())?;
        write_file(&dir.join("config.json"), config.as_bytes())?;
    }
    let total = trainer.config().total_steps;
    let bar = progress_bar(total, args.json);
    bar.set_position(trainer.progress().steps.min(total));
    let mut observer = CliObserver::new(out, args.json, bar.clone(), trainer.progress().steps)?;
    let outcome = trainer
        .run(&mut observer, &StopSignal::default())
        .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    observer.flush_error()?;
    let Outcome::Finished(result) = outcome else {
        return Err("training was cancelled".into());
    };
    let summary = serde_json::to_string(&result).map_err(|e| e.to_string())?;
    if let Some(dir) = out {
        write_file(&dir.join("summary.json"), summary.as_bytes())?;
        let checkpoint = trainer.checkpoint().map_err(|e| e.to_string())?;
        write_file(&dir.join("checkpoint.cppo"), &checkpoint.to_bytes())?;
    }
    if args.json {
        println!("{summary}");
    } else {
        let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
        eprintln!(
            "{} {} seed {}: final reward {:.1} +- {:.1} | coverage online {} window {} eval {} | q-hat {} | {:.0} steps/s, {:.1} s",
            result.env,
            result.algorithm,
            result.seed,
            result.final_reward,
            result.final_reward_std,
            opt(result.coverage_online),
            opt(result.coverage_window),
            opt(result.coverage_eval),
            opt(result.q_hat),
            result.steps_per_second,
            result.wall_seconds
        );
    }
    Ok(())
}

fn overrides(args: &TrainArgs) -> Result<ConfigOverrides, String> {
    let mut o = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?
        }
        None => ConfigOverrides::default(),
    };
    // A flag that is given wins over the file; one that is not leaves the file's value.
    macro_rules! take {
        ($($field:ident <- $arg:expr),*) => { $(if let Some(v) = $arg { o.$field = Some(v); })* };
    }
    take!(env <- args.env.clone(), algorithm <- args.algo, seed <- args.seed,
          total_steps <- args.total_steps, alpha <- args.alpha,
          exploration_lambda <- args.lambda, n_cal <- args.n_cal,
          env_options <- args.env_options.clone(), backend <- args.backend,
          calibration <- args.calibration, calibration_set <- args.calibration_set);
    if o.env.is_none() {
        return Err("no environment: give --env, or \"env\" in the --config file".into());
    }
    Ok(o)
}

/// Streams metrics to the terminal and to `--out`.
struct CliObserver {
    json: bool,
    bar: ProgressBar,
    metrics: Option<std::io::BufWriter<std::fs::File>>,
    error: Option<String>,
}

impl CliObserver {
    fn new(
        out: Option<&Path>,
        json: bool,
        bar: ProgressBar,
        resumed_at: u64,
    ) -> Result<Self, String> {
        let metrics = match out {
            Some(dir) => {
                let path = dir.join("metrics.jsonl");
                // A resumed run appends to the history it continues.
                let file = std::fs::OpenOptions::new()
                    .create(true)
                    .append(resumed_at > 0)
                    .write(true)
                    .truncate(resumed_at == 0)
                    .open(&path)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
                Some(std::io::BufWriter::new(file))
            }
            None => None,
        };
        Ok(CliObserver {
            json,
            bar,
            metrics,
            error: None,
        })
    }

    fn flush_error(&mut self) -> CliResult {
        if let Some(w) = self.metrics.as_mut() {
            w.flush().map_err(|e| e.to_string())?;
        }
        self.error.take().map_or(Ok(()), Err)
    }
}

impl Observer for CliObserver {
    fn metric(&mut self, point: &MetricPoint) {
        self.bar
            .set_position(point.step.min(self.bar.length().unwrap_or(u64::MAX)));
        if let Some(reward) = point.eval_reward_mean {
            let q = point
                .q_hat
                .map_or(String::new(), |q| format!("  q-hat {q:.2}"));
            self.bar.set_message(format!("eval {reward:.1}{q}"));
        }
        let line = match serde_json::to_string(point) {
            Ok(line) => line,
            Err(e) => {
                self.error = Some(e.to_string());
                return;
            }
        };
        if self.json && point.eval_reward_mean.is_some() {
            println!("{line}");
        }
        if let Some(w) = self.metrics.as_mut()
            && let Err(e) = writeln!(w, "{line}")
        {
            self.error.get_or_insert(e.to_string());
        }
    }

    fn checkpoint(&mut self, _checkpoint: &Checkpoint, _evaluation: &Evaluation) {}
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::super::{Cli, Command};
    use super::*;

    fn train_args(flags: &[&str]) -> TrainArgs {
        let cli = Cli::try_parse_from([["cp-ppo", "train"].as_slice(), flags].concat()).unwrap();
        match cli.command {
            Command::Train(args) => args,
            _ => unreachable!(),
        }
    }

    #[test]
    fn a_given_flag_overrides_the_config_file_and_one_not_given_leaves_it() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("config.json");
        std::fs::write(
            &file,
            r#"{"env": "Pendulum-v1", "algorithm": "ppo", "seed": 4, "backend": "flex"}"#,
        )
        .unwrap();
        let file = file.to_str().unwrap();

        let from_file = overrides(&train_args(&["--config", file]))
            .unwrap()
            .resolve()
            .unwrap();
        assert_eq!(
            from_file.env, "Pendulum-v1",
            "--env is optional with a file"
        );
        assert_eq!(
            from_file.algorithm,
            Algorithm::Ppo,
            "the file's algorithm stays"
        );
        assert_eq!(from_file.seed, 4);

        let flags = [
            "--config",
            file,
            "--algo",
            "cp-ppo",
            "--seed",
            "9",
            "--env",
            "CartPole-v1",
        ];
        let overridden = overrides(&train_args(&flags)).unwrap().resolve().unwrap();
        assert_eq!(
            (
                overridden.env.as_str(),
                overridden.algorithm,
                overridden.seed
            ),
            ("CartPole-v1", Algorithm::CpPpo, 9)
        );
        assert_eq!(
            train_args(&["--env", "CartPole-v1", "--backend", "ndarray"]).backend,
            Some(BackendKind::Ndarray)
        );
        let error = overrides(&train_args(&["--seed", "1"])).unwrap_err();
        assert!(error.contains("--env"), "{error}");
    }
}
