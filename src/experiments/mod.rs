//! Reproduction of the paper's tables and figures: `cp-ppo reproduce <experiment>`.
//!
//! An experiment is a plan of runs ([`plan`]), trained in parallel and resumably ([`runner`]),
//! stored as `runs.jsonl` + `curves/` ([`records`]), then aggregated into `summary.md`
//! ([`summary`]) and drawn ([`plots`]). The trainer is the same one the CLI and the service
//! use, driven through its observer.

pub mod aggregate;
pub mod inference;
pub mod paper;
pub mod plan;
pub mod plots;
pub mod records;
pub mod reference;
pub mod runner;
pub mod summary;
pub mod sweep;

use std::path::{Path, PathBuf};

pub use plan::{EXPERIMENTS, Experiment, RunSpec, Variant};
pub use records::{CurvePoint, RunRecord};
pub use runner::RunReport;

use crate::agent::config::ConfigError;

/// Errors of an experiment. A failing run is not one: it is reported and the others go on.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error(
        "{} holds run {id} with another configuration (another --total-steps?); use another --out or remove that file",
        path.display()
    )]
    Mismatch { id: String, path: PathBuf },
    #[error("run {id}: {message}")]
    Run { id: String, message: String },
    #[error("plot {}: {message}", path.display())]
    Plot { path: PathBuf, message: String },
}

/// What `cp-ppo reproduce` was asked.
#[derive(Debug, Clone)]
pub struct ReproduceOptions {
    pub experiment: Experiment,
    /// Seeds per configuration; None takes [`Experiment::default_seeds`].
    pub seeds: Option<usize>,
    /// Runs trained at the same time, one std thread each.
    pub jobs: usize,
    /// The results root: the experiment writes into `<out>/<experiment>/`.
    pub out: PathBuf,
    /// Overrides every run's `total_steps` (smoke runs).
    pub total_steps: Option<u64>,
    /// Draw a progress bar on stderr (a line per finished run is printed either way).
    pub show_bar: bool,
    /// Train the missing runs; false only rewrites the summary and plots from the finished ones.
    pub train: bool,
}

/// What `reproduce` did and wrote.
#[derive(Debug, Clone)]
pub struct Reproduction {
    pub dir: PathBuf,
    pub runs: RunReport,
    pub summary: PathBuf,
    pub plots: Vec<PathBuf>,
}

/// Trains what is missing, then (re)writes the summary and the plots from everything finished.
pub fn reproduce(options: &ReproduceOptions) -> Result<Reproduction, ExperimentError> {
    let experiment = options.experiment;
    let dir = options.out.join(experiment.name());
    let seeds = options.seeds.unwrap_or(experiment.default_seeds());
    let plan = plan::plan(experiment, seeds, options.total_steps)?;
    let runs = if options.train {
        runner::run_plan(&dir, &plan, options.jobs, options.show_bar)?
    } else {
        let (mut report, pending) = runner::survey(&dir, &plan)?;
        report.untrained = pending.len();
        report
    };
    let results = Results::load(experiment, &dir, &plan)?;
    let summary = summary::write(&results)?;
    let plots = plots::draw(&results)?;
    Ok(Reproduction {
        dir,
        runs,
        summary,
        plots,
    })
}

/// The finished runs of one plan, grouped by (environment, variant) in table order.
pub struct Results {
    pub experiment: Experiment,
    pub dir: PathBuf,
    pub groups: Vec<Group>,
}

/// The runs of one configuration, by seed.
pub struct Group {
    pub env: String,
    pub variant: Variant,
    pub records: Vec<RunRecord>,
}

impl Results {
    /// Only the plan's runs count: a folder that also holds more seeds from an earlier, larger
    /// run is summarised for the seeds asked now.
    pub fn load(
        experiment: Experiment,
        dir: &Path,
        plan: &[RunSpec],
    ) -> Result<Results, ExperimentError> {
        let mut records = records::load_records(dir)?;
        records.retain(|r| plan.iter().any(|s| s.id == r.id));
        records.sort_by_key(|r| r.result.seed);
        let mut groups = Vec::new();
        for env in experiment.envs() {
            for variant in experiment.variants() {
                let records = records
                    .iter()
                    .filter(|r| r.result.env == *env && r.variant == variant.key)
                    .cloned()
                    .collect();
                groups.push(Group {
                    env: env.to_string(),
                    variant,
                    records,
                });
            }
        }
        Ok(Results {
            experiment,
            dir: dir.to_path_buf(),
            groups,
        })
    }

    /// The group of `env` and variant `key`.
    pub fn group(&self, env: &str, key: &str) -> Option<&Group> {
        self.groups
            .iter()
            .find(|g| g.env == env && g.variant.key == key)
    }

    /// The curves of a group's runs, in seed order.
    pub fn curves(&self, group: &Group) -> Result<Vec<Vec<CurvePoint>>, ExperimentError> {
        group
            .records
            .iter()
            .map(|r| records::read_curve(&self.dir, &r.id))
            .collect()
    }
}
