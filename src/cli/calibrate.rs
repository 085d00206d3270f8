//! `cp-ppo calibrate`: certifies a checkpoint on i.i.d. episodes of its frozen policy.

use std::path::PathBuf;

use clap::Args;

use cp_ppo::agent::certify::{CertifiedPolicy, CertifyOptions, FrozenPolicy};
use cp_ppo::agent::checkpoint::Checkpoint;
use cp_ppo::agent::score::ScoreChoice;
use cp_ppo::agent::stop::StopSignal;

use super::{CliResult, progress_bar, write_file};

#[derive(Args)]
pub(super) struct CalibrateArgs {
    /// A checkpoint file (`train --out DIR` writes DIR/checkpoint.cppo; the service serves
    /// GET /jobs/{id}/checkpoints/{n}).
    #[arg(long)]
    checkpoint: PathBuf,
    /// Calibration episodes M_cal [default: the run's certify_episodes, 1000 when it is 0].
    #[arg(long)]
    episodes: Option<usize>,
    /// Held-out test episodes M_test [default: the run's certify_test_episodes].
    #[arg(long)]
    test_episodes: Option<usize>,
    /// Seed of the episodes [default: the run's seed].
    #[arg(long)]
    seed: Option<u64>,
    /// The policy to certify: `sampled` (as trained) or `greedy` (the deterministic action)
    /// [default: sampled].
    #[arg(long, value_parser = parse_policy)]
    policy: Option<CertifiedPolicy>,
    /// The conformal score: `sigma` (the paper's |G - V| / sigma(s)), `constant` (|G - V|),
    /// `refit` (|G - V| / (a + b sigma(s)), fitted on a third of the calibration episodes) or
    /// `auto` (the narrowest of the three, chosen on that third) [default: sigma].
    #[arg(long, value_parser = parse_score)]
    score: Option<ScoreChoice>,
    /// Miscoverage rate to read the certification at [default: the run's alpha].
    #[arg(long)]
    alpha: Option<f64>,
    /// Threads playing episodes (the result does not depend on it) [default: the cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Write the certification (every drawn state) to this JSON file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the summary as one JSON line instead of text.
    #[arg(long)]
    json: bool,
}

pub(super) fn calibrate(args: CalibrateArgs) -> CliResult {
    let path = &args.checkpoint;
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let checkpoint =
        Checkpoint::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    let config = checkpoint.config();
    let options = CertifyOptions {
        score: args.score.unwrap_or_default(),
        ..CertifyOptions::asked(
            config,
            args.episodes,
            args.test_episodes,
            args.seed,
            args.policy,
        )
    };
    let alpha = args.alpha.unwrap_or(config.alpha);
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(format!(
            "--alpha {alpha} is outside the allowed range (0, 1)"
        ));
    }
    if args.threads == Some(0) {
        return Err("--threads must be at least 1".into());
    }
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let policy = FrozenPolicy::from_checkpoint(&checkpoint).map_err(|e| e.to_string())?;
    let total = (options.episodes + options.test_episodes) as u64;
    let bar = progress_bar(total, args.json);
    bar.set_message("episodes");
    let progress = |done: usize| bar.set_position(done as u64);
    let certification = policy
        .certify(&options, threads, &StopSignal::default(), &progress)
        .map_err(|e| e.to_string())?
        .ok_or("the certification was cancelled")?;
    bar.finish_and_clear();
    if let Some(out) = &args.out {
        let json = serde_json::to_vec(&certification).map_err(|e| e.to_string())?;
        write_file(out, &json)?;
    }
    let served = certification.served();
    let level = served.certification.level(alpha);
    if args.json {
        let summary = serde_json::json!({
            "env": config.env, "algorithm": config.algorithm.name(), "step": checkpoint.step,
            "episodes": options.episodes, "test_episodes": options.test_episodes,
            "seed": options.seed, "uncertainty_head": certification.uncertainty_head,
            "env_steps": certification.env_steps, "seconds": certification.seconds,
            "level": level, "score": served.report,
        });
        println!("{summary}");
    } else {
        let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
        eprintln!(
            "{} {} at step {}: certified q-hat {} at alpha {alpha} from {} episodes | test \
             coverage {} [{}, {}] over {} episodes (target >= {:.3}) | median width {} | {} env \
             steps, {:.1} s",
            config.env,
            config.algorithm.name(),
            checkpoint.step,
            opt(level.q_hat),
            level.n,
            opt(level.test_coverage),
            opt(level.test_coverage_low),
            opt(level.test_coverage_high),
            level.test_n,
            1.0 - alpha,
            opt(level.median_width),
            certification.env_steps,
            certification.seconds
        );
        if let Some(report) = &served.report {
            eprintln!(
                "score {}: median test widths at alpha 0.1 of sigma {}, constant {}, refit {}                  (calibrated on the {} episodes after the {} that chose)",
                cp_ppo::names::name_of(&report.chosen),
                opt(report.sigma_width),
                opt(report.constant_width),
                opt(report.refit_width),
                level.n,
                report.selection_episodes
            );
        }
    }
    Ok(())
}

fn parse_score(text: &str) -> Result<ScoreChoice, String> {
    cp_ppo::names::by_name(text)
        .map_err(|_| format!("'{text}' is not sigma, constant, refit or auto"))
}

fn parse_policy(text: &str) -> Result<CertifiedPolicy, String> {
    cp_ppo::names::by_name(text).map_err(|_| format!("'{text}' is not sampled or greedy"))
}
