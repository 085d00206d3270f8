//! `cp-ppo env ...`: inspect the environments, replay actions, check and time an env server.

use std::io::{BufRead, Write};
use std::sync::Arc;

use clap::{Args, Subcommand, ValueEnum};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use cp_ppo::env::remote::{self, AddressPolicy};
use cp_ppo::env::{self, EnvOptions, OwnedAction, Space};

use super::{CliResult, parse_env_options};

#[derive(Subcommand)]
pub(super) enum EnvCommand {
    /// Set a physical state and step actions; reads {"env", "state", "actions"} on stdin.
    Replay,
    /// Play episodes with a seeded policy; one {"return", "length"} line per episode.
    Stats(StatsArgs),
    /// Check an env server against the protocol (docs/ENV_PROTOCOL.md): one line per check,
    /// a non-zero exit when any fails.
    Check(CheckArgs),
    /// Env steps per second through an env server, as a training run steps it; one JSON line.
    Bench(BenchArgs),
}

#[derive(Args)]
pub(super) struct CheckArgs {
    /// host:port of the env server.
    address: String,
    /// Envs on the vector connections.
    #[arg(long, default_value_t = 4)]
    num_envs: usize,
    /// Vector steps of random actions.
    #[arg(long, default_value_t = 500)]
    steps: usize,
}

#[derive(Args)]
pub(super) struct BenchArgs {
    /// host:port of the env server.
    address: String,
    #[arg(long, default_value_t = 8)]
    num_envs: usize,
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
}

#[derive(Args)]
pub(super) struct StatsArgs {
    #[arg(long)]
    env: String,
    /// Keyword arguments of gymnasium.make as JSON, e.g. '{"enable_wind": true}'.
    #[arg(long, value_parser = parse_env_options)]
    env_options: Option<EnvOptions>,
    #[arg(long, value_enum, default_value = "random")]
    policy: StatsPolicy,
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(Clone, Copy, ValueEnum)]
enum StatsPolicy {
    Random,
    Heuristic,
}

/// The env server's addresses: any host the operator names on the command line.
fn env_server(address: &str) -> Result<Vec<std::net::SocketAddr>, String> {
    AddressPolicy::parse("any")?.resolve(address)
}

fn check_env_server(args: CheckArgs) -> CliResult {
    let checks = remote::conformance::check(&env_server(&args.address)?, args.num_envs, args.steps);
    let failed = checks.iter().filter(|c| c.failure.is_some()).count();
    for check in &checks {
        match &check.failure {
            None => println!("ok    {}", check.name),
            Some(why) => println!("FAIL  {}\n      {why}", check.name),
        }
    }
    println!("{} passed, {failed} failed", checks.len() - failed);
    if failed > 0 {
        return Err(format!(
            "{} does not follow the env-server protocol",
            args.address
        ));
    }
    Ok(())
}

fn bench_env_server(args: BenchArgs) -> CliResult {
    let addresses = env_server(&args.address)?;
    let spec = remote::probe(&addresses, remote::DEFAULT_TIMEOUT).map_err(|(_, m)| m)?;
    let limit = (spec.max_episode_steps == 0).then_some(1000);
    let registration = remote::Registration::from_spec(
        "bench",
        &args.address,
        spec,
        limit,
        remote::DEFAULT_TIMEOUT,
    )?;
    let env_name = registration.env_name.clone();
    let known = Arc::new(remote::KnownEnv::new(registration, addresses));
    let rate = remote::conformance::bench(
        known,
        args.num_envs,
        std::time::Duration::from_secs_f64(args.seconds),
    )?;
    println!(
        "{}",
        serde_json::json!({"env": env_name, "n_envs": args.num_envs, "env_steps_per_second": rate})
    );
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ReplayInput {
    env: String,
    state: Vec<f64>,
    actions: Vec<serde_json::Value>,
}

fn replay() -> CliResult {
    let mut input = String::new();
    for line in std::io::stdin().lock().lines() {
        input.push_str(&line.map_err(|e| format!("cannot read stdin: {e}"))?);
        input.push('\n');
    }
    let request: ReplayInput = serde_json::from_str(&input).map_err(|e| {
        format!(
            r#"stdin must be one JSON object {{"env": ID, "state": [..], "actions": [..]}}: {e}"#
        )
    })?;
    let mut env = env::make(&request.env).map_err(|e| e.to_string())?;
    env.reset(Some(0)).map_err(|e| e.to_string())?;
    env.set_state(&request.state).map_err(|e| e.to_string())?;
    let space = env.action_space();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for (i, raw) in request.actions.iter().enumerate() {
        let parsed = parse_action(&space, raw).map_err(|e| format!("action {i}: {e}"))?;
        let step = env
            .step(parsed.as_action())
            .map_err(|e| format!("action {i}: {e}"))?;
        let obs: Vec<f64> = step.obs.iter().map(|&x| x as f64).collect();
        let line = serde_json::json!({
            "obs": obs, "reward": step.reward, "terminated": step.terminated, "truncated": step.truncated,
        });
        writeln!(out, "{line}").map_err(|e| e.to_string())?;
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok(())
}

/// An action parsed from JSON, owning its values.
fn parse_action(space: &Space, raw: &serde_json::Value) -> Result<OwnedAction, String> {
    match space {
        Space::Discrete { n } => raw
            .as_u64()
            .filter(|&a| (a as usize) < *n)
            .map(|a| OwnedAction::Discrete(a as usize))
            .ok_or_else(|| format!("{raw} is not an integer in [0, {})", n)),
        Space::Box { low, .. } => {
            let values: Option<Vec<f32>> = raw.as_array().map(|a| {
                a.iter()
                    .filter_map(|v| v.as_f64().map(|x| x as f32))
                    .collect()
            });
            match values {
                Some(v)
                    if v.len() == low.len()
                        && raw.as_array().is_some_and(|a| a.len() == v.len()) =>
                {
                    Ok(OwnedAction::Continuous(v))
                }
                _ => Err(format!("{raw} is not a list of {} numbers", low.len())),
            }
        }
    }
}

fn stats(args: StatsArgs) -> CliResult {
    let options = args.env_options.unwrap_or_default();
    let mut env = env::make_with(&args.env, &options).map_err(|e| e.to_string())?;
    if let StatsPolicy::Heuristic = args.policy
        && env::heuristic_controller(env.as_ref()).is_none()
    {
        return Err(format!(
            "{} has no heuristic controller; heuristic controllers exist for LunarLander-v3 and BipedalWalker-v3",
            args.env
        ));
    }
    if args.episodes == 0 {
        return Err("--episodes must be at least 1".into());
    }
    let space = env.action_space();
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for episode in 0..args.episodes {
        // Seed once, then let the env's stream continue, as a Gymnasium script would.
        let mut obs = env
            .reset((episode == 0).then_some(args.seed))
            .map_err(|e| e.to_string())?;
        let mut controller = match args.policy {
            StatsPolicy::Heuristic => env::heuristic_controller(env.as_ref()),
            StatsPolicy::Random => None,
        };
        let (mut ret, mut length) = (0.0f64, 0usize);
        let truncated = loop {
            let action = match &mut controller {
                Some(controller) => controller.act(&obs),
                None => space.sample(&mut rng),
            };
            let step = env.step(action.as_action()).map_err(|e| e.to_string())?;
            ret += step.reward;
            length += 1;
            obs = step.obs;
            if step.terminated || step.truncated {
                break step.truncated;
            }
        };
        writeln!(
            out,
            "{}",
            serde_json::json!({"return": ret, "length": length, "truncated": truncated})
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}

pub(super) fn run(command: EnvCommand) -> CliResult {
    match command {
        EnvCommand::Replay => replay(),
        EnvCommand::Stats(args) => stats(args),
        EnvCommand::Check(args) => check_env_server(args),
        EnvCommand::Bench(args) => bench_env_server(args),
    }
}
