//! `cp-ppo reproduce`: a table or figure of the paper, resumable.

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::Args;

use cp_ppo::experiments::{self, Experiment, ReproduceOptions};

use super::CliResult;

#[derive(Args)]
pub(super) struct ReproduceArgs {
    /// table3, table4, alpha, ncal, overhead; calibration (every calibration method, online) and certified (the
    /// certified calibration of every final checkpoint), not in the paper.
    experiment: Experiment,
    /// Seeds per configuration [default: 10 for table3, 5 for table4, 3 otherwise].
    #[arg(long)]
    seeds: Option<usize>,
    /// Runs trained at once, one thread each (use 1 for overhead: parallel runs share cores).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Results root; the experiment writes into <out>/<experiment>/.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Override every run's total_steps (smoke runs).
    #[arg(long)]
    total_steps: Option<u64>,
    /// Train nothing: rewrite the summary and plots from the runs finished so far.
    #[arg(long)]
    no_train: bool,
    /// Train nothing: print the experiment's sweep specs (specs/<experiment>.json, with
    /// --seeds and --total-steps applied), one JSON per line, each a body for POST /sweeps.
    #[arg(long, conflicts_with_all = ["no_train", "jobs", "out"])]
    spec: bool,
}

pub(super) fn reproduce(args: ReproduceArgs) -> CliResult {
    if args.jobs == 0 || args.seeds == Some(0) {
        return Err("--jobs and --seeds must be at least 1".into());
    }
    if args.spec {
        let seeds = args.seeds.unwrap_or(args.experiment.default_seeds());
        for spec in experiments::plan::sized(args.experiment, seeds, args.total_steps) {
            println!(
                "{}",
                serde_json::to_string(&spec).map_err(|e| e.to_string())?
            );
        }
        return Ok(());
    }
    let options = ReproduceOptions {
        experiment: args.experiment,
        seeds: args.seeds,
        jobs: args.jobs,
        out: args.out,
        total_steps: args.total_steps,
        show_bar: std::io::stderr().is_terminal(),
        train: !args.no_train,
    };
    let done = experiments::reproduce(&options).map_err(|e| e.to_string())?;
    let runs = &done.runs;
    eprintln!(
        "{}: {} run(s) trained, {} already finished",
        done.dir.display(),
        runs.ran,
        runs.skipped
    );
    if runs.untrained > 0 {
        eprintln!(
            "{} run(s) of the plan not trained yet (--no-train); the summary has the others",
            runs.untrained
        );
    }
    for path in std::iter::once(&done.summary).chain(&done.plots) {
        eprintln!("wrote {}", path.display());
    }
    if runs.failed.is_empty() {
        Ok(())
    } else {
        let failed: Vec<String> = runs
            .failed
            .iter()
            .map(|(id, e)| format!("{id}: {e}"))
            .collect();
        Err(format!(
            "{} run(s) failed:\n{}",
            failed.len(),
            failed.join("\n")
        ))
    }
}
