//! The `cp-ppo` command line, one file per command; thin: each parses its flags, calls the
//! library and returns its failure as a sentence.

mod calibrate;
mod env;
mod openapi;
mod reproduce;
mod serve;
mod train;
mod worker;
use std::io::IsTerminal;
use std::path::Path;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use cp_ppo::env::EnvOptions;

#[derive(Parser)]
#[command(
    name = "cp-ppo",
    version,
    about = "Conformalized PPO: train, serve and inspect"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train PPO or CP-PPO on one environment with the paper's preset (Table 2).
    Train(train::TrainArgs),
    /// Inspect the environments.
    #[command(subcommand)]
    Env(env::EnvCommand),
    /// Run the training service: REST API, WebSocket stream, worker pool, SQLite store.
    Serve(serve::ServeArgs),
    /// Run workers only: they train the jobs queued in a database that `serve` processes (with
    /// `--workers 0` or not) share with them.
    Worker(worker::WorkArgs),
    /// Print the service's OpenAPI document.
    Openapi,
    /// Reproduce a table or figure of the paper: trains the missing runs (resumable), then
    /// writes <out>/<experiment>/ runs.jsonl, curves/, summary.md and the plots.
    Reproduce(reproduce::ReproduceArgs),
    /// Certify a checkpoint: split-conformal calibration on i.i.d. episodes of the frozen
    /// policy, and the coverage on held-out ones.
    Calibrate(calibrate::CalibrateArgs),
}

impl Cli {
    /// Runs the command; its failure is a sentence for the terminal.
    pub fn run(self) -> CliResult {
        match self.command {
            Command::Train(args) => train::train(args),
            Command::Env(command) => env::run(command),
            Command::Serve(args) => serve::serve(args),
            Command::Worker(args) => worker::worker(args),
            Command::Openapi => openapi::openapi(),
            Command::Reproduce(args) => reproduce::reproduce(args),
            Command::Calibrate(args) => calibrate::calibrate(args),
        }
    }
}

pub type CliResult = Result<(), String>;

fn seconds(flag: &str, value: f64) -> Result<std::time::Duration, String> {
    std::time::Duration::try_from_secs_f64(value).map_err(|e| format!("{flag} {value}: {e}"))
}

/// A flag's value by the serde name of `T` (the names the config files and the API use).
fn serde_name<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(text.to_string())).map_err(|e| e.to_string())
}

fn progress_bar(total: u64, json: bool) -> ProgressBar {
    if json || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} steps  {msg}  [{elapsed_precise} < {eta}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

fn write_file(path: &Path, bytes: &[u8]) -> CliResult {
    std::fs::write(path, bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn init_log() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,sqlx=warn".into()),
        )
        // Colour codes only for a terminal, not for a container's log or a file.
        .with_ansi(std::io::stdout().is_terminal())
        .init();
}

/// Ctrl-C or SIGTERM.
async fn shutdown_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term =
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(s) => s,
                Err(_) => return ctrl_c.await.unwrap_or(()),
            };
        tokio::select! {
            _ = ctrl_c => {},
            _ = term.recv() => {},
        }
    }
    #[cfg(not(unix))]
    ctrl_c.await.unwrap_or(());
}

/// `--env-options`: a JSON object.
fn parse_env_options(text: &str) -> Result<EnvOptions, String> {
    serde_json::from_str(text).map_err(|e| format!("not a JSON object of options: {e}"))
}
