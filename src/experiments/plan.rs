//! What each experiment runs: the grid of (environment, variant, seed) as complete configs.
//!
//! An experiment is a list of sweep specs kept in the repository (`specs/<experiment>.json`,
//! one per env), the very specs `POST /sweeps` takes: each variant is a set of job fields on
//! top of the Table 2 preset, so an experiment's run and a `cp-ppo train` / `POST /jobs` /
//! `POST /sweeps` with the same fields are the same run. Ablations are configuration switches,
//! never forks (docs/ARCHITECTURE.md).

use super::sweep::SweepSpec;
use crate::agent::config::{ConfigError, ConfigOverrides, PRESET_ENVS, TrainConfig};

/// One of the paper's experiments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    /// Table 3 (and Figures 3, 7): PPO vs CP-PPO on all five environments, with a control not
    /// in the paper: PPO with CP-PPO's mean entropy coefficient.
    Table3,
    /// Table 4: the five ablation variants on Pendulum-v1, and a sixth not in the paper: the
    /// uncertainty head on detached critic features.
    Table4,
    /// Table 5 and Figure 5: miscoverage rate alpha on Pendulum-v1.
    Alpha,
    /// Figure 6: calibration window size N_cal on Pendulum-v1.
    Ncal,
    /// Section 5.7: wall-clock overhead of CP-PPO over PPO, interleaved pairs.
    Overhead,
    /// Not in the paper: every calibration method and set scored online on the same training
    /// streams, all five envs, at three alphas.
    Calibration,
    /// Not in the paper: the step sizes of the online calibrations, chosen on seeds no other
    /// experiment evaluates (100 and 101), every env at alpha = 0.1.
    CalibrationTuning,
    /// Not in the paper: the certified calibration of every run's final checkpoint (PPO and
    /// CP-PPO, all five envs), its test coverage at several alphas and its width against the
    /// constant-width interval of the same checkpoint.
    Certified,
}

pub const EXPERIMENTS: &[Experiment] = &[
    Experiment::Table3,
    Experiment::Table4,
    Experiment::Alpha,
    Experiment::Ncal,
    Experiment::Overhead,
    Experiment::CalibrationTuning,
    Experiment::Calibration,
    Experiment::Certified,
];

impl Experiment {
    /// The name on the command line and of the results folder.
    pub fn name(self) -> &'static str {
        match self {
            Experiment::Table3 => "table3",
            Experiment::Table4 => "table4",
            Experiment::Alpha => "alpha",
            Experiment::Ncal => "ncal",
            Experiment::Overhead => "overhead",
            Experiment::Calibration => "calibration",
            Experiment::CalibrationTuning => "calibration_tuning",
            Experiment::Certified => "certified",
        }
    }

    /// Seeds per configuration when none are asked for: its specs' seeds (the paper's 10,
    /// section 5.1, for Table 3; 5 for Table 4 and the calibration comparison; the paper does
    /// not say for the sweeps, we take 3; the overhead takes 3 interleaved pairs).
    pub fn default_seeds(self) -> usize {
        self.specs()[0].seeds.len()
    }

    /// Its sweep specs, one per env in [`Experiment::envs`]' order: `specs/<name>.json`.
    pub fn specs(self) -> Vec<SweepSpec> {
        let text = match self {
            Experiment::Table3 => include_str!("../../specs/table3.json"),
            Experiment::Table4 => include_str!("../../specs/table4.json"),
            Experiment::Alpha => include_str!("../../specs/alpha.json"),
            Experiment::Ncal => include_str!("../../specs/ncal.json"),
            Experiment::Overhead => include_str!("../../specs/overhead.json"),
            Experiment::Calibration => include_str!("../../specs/calibration.json"),
            Experiment::CalibrationTuning => include_str!("../../specs/calibration_tuning.json"),
            Experiment::Certified => include_str!("../../specs/certified.json"),
        };
        serde_json::from_str(text).expect("the committed specs parse (a test reads them all)")
    }

    /// The environments it runs on, in the paper's order.
    pub fn envs(self) -> &'static [&'static str] {
        match self {
            Experiment::Table3
            | Experiment::Overhead
            | Experiment::Certified
            | Experiment::Calibration
            | Experiment::CalibrationTuning => &PRESET_ENVS,
            Experiment::Table4 | Experiment::Alpha | Experiment::Ncal => &["Pendulum-v1"],
        }
    }

    /// The configurations compared, in table order: the variants of its specs (the same names
    /// and labels on every env; their fields may differ by env, as the matched-entropy
    /// control's `ent_coef`).
    pub fn variants(self) -> Vec<Variant> {
        let specs = self.specs();
        specs[0]
            .variants
            .iter()
            .map(|v| Variant {
                key: v.name.clone(),
                label: v.label.clone().unwrap_or_else(|| v.name.clone()),
                fields: specs
                    .iter()
                    .filter_map(|spec| {
                        let fields = &spec.variants.iter().find(|w| w.name == v.name)?.fields;
                        Some((spec.base.env.clone()?, fields.clone()))
                    })
                    .collect(),
            })
            .collect()
    }
}

impl std::fmt::Display for Experiment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Experiment {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        EXPERIMENTS
            .iter()
            .copied()
            .find(|e| e.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = EXPERIMENTS.iter().map(|e| e.name()).collect();
                format!("unknown experiment '{s}'; allowed: {}", names.join(", "))
            })
    }
}

/// The alpha grid of section 5.5.2 / Table 5.
pub const ALPHAS: &[f64] = &[0.01, 0.05, 0.1, 0.2, 0.3];
/// The miscoverage rates of the calibration comparison.
pub const CALIBRATION_ALPHAS: &[f64] = &[0.05, 0.1, 0.2];
/// Mean beta(s) of CP-PPO per env: the mean over the 10 seeds of the mean `beta_mean` over
/// every update, in the committed `results/table3/curves/<env>.cp-ppo.s*.jsonl` (a test
/// recomputes them). PPO with `ent_coef` = c2 + this weighs entropy as CP-PPO does on average.
pub const MEAN_BETA: [(&str, f64); 5] = [
    ("CartPole-v1", 0.02291),
    ("Pendulum-v1", 0.02206),
    ("Acrobot-v1", 0.04303),
    ("LunarLander-v3", 0.01036),
    ("BipedalWalker-v3", 0.01272),
];
/// The miscoverage rates the certified experiment reads every certification at.
pub const CERTIFIED_ALPHAS: &[f64] = &[0.05, 0.1, 0.2];
/// The N_cal grid of section 5.5.2 / Figure 6.
pub const N_CALS: &[usize] = &[100, 250, 500, 1000, 2000];

/// One configuration of an experiment.
#[derive(Debug, Clone)]
pub struct Variant {
    /// Slug used in run ids and file names.
    pub key: String,
    /// What the tables print.
    pub label: String,
    /// Its job fields on each env.
    fields: Vec<(String, serde_json::Map<String, serde_json::Value>)>,
}

impl Variant {
    /// The variant's fields on `env`.
    pub fn overrides_for(&self, env: &str) -> Result<ConfigOverrides, ConfigError> {
        let fields = self
            .fields
            .iter()
            .find(|(e, _)| e == env)
            .map(|(_, fields)| fields.clone())
            .ok_or_else(|| ConfigError::UnknownEnv(env.to_string()))?;
        let mut overrides: ConfigOverrides =
            serde_json::from_value(serde_json::Value::Object(fields))
                .expect("the committed specs' fields are job fields (a test expands them)");
        overrides.env = Some(env.to_string());
        Ok(overrides)
    }
}

/// One training run of an experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// `<env>.<variant>.s<seed>`: unique in an experiment, the name of its curve file.
    pub id: String,
    /// The variant's key.
    pub variant: String,
    pub config: TrainConfig,
    /// Certify the final checkpoint (agent::certify) after training.
    pub certify: bool,
}

/// The runs of `experiment` on its first `seeds` seeds, seed-major (every configuration of seed 0
/// first), so an interrupted experiment leaves balanced groups and the overhead's PPO and
/// CP-PPO runs of a pair sit next to each other. `total_steps` overrides every preset.
pub fn plan(
    experiment: Experiment,
    seeds: usize,
    total_steps: Option<u64>,
) -> Result<Vec<RunSpec>, ConfigError> {
    let specs = sized(experiment, seeds, total_steps);
    let mut planned = Vec::new();
    for spec in &specs {
        let configs = spec.expand().map_err(|e| ConfigError::Invalid {
            field: "specs",
            message: format!("{}: {e}", spec.name),
        })?;
        planned.push((spec.base.env.clone().unwrap_or_default(), configs));
    }
    let mut runs = Vec::new();
    for slot in 0..seeds {
        for (env, configs) in &planned {
            for config in configs {
                let variant = config.variant.as_ref().map_or("base", |v| &v.name);
                let (seed, body) = &config.jobs[slot];
                runs.push(RunSpec {
                    id: format!("{env}.{variant}.s{seed}"),
                    variant: variant.to_string(),
                    config: body.resolve()?,
                    certify: experiment == Experiment::Certified,
                });
            }
        }
    }
    Ok(runs)
}

/// The experiment's specs on their first `seeds` seeds (more continue after the last: the
/// specs' seeds are consecutive), with `total_steps` over every run when given: what
/// `cp-ppo reproduce --spec` prints for `POST /sweeps`.
pub fn sized(experiment: Experiment, seeds: usize, total_steps: Option<u64>) -> Vec<SweepSpec> {
    let mut specs = experiment.specs();
    for spec in &mut specs {
        let first = spec.seeds.first().copied().unwrap_or(0);
        spec.seeds = (first..first + seeds as u64).collect();
        if total_steps.is_some() {
            spec.base.total_steps = total_steps;
        }
    }
    specs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::config::Algorithm;

    #[test]
    fn table4_variants_are_the_papers_switches() {
        let runs = plan(Experiment::Table4, 1, None).unwrap();
        let switches: Vec<_> = runs
            .iter()
            .map(|r| {
                let c = &r.config;
                (
                    c.uncertainty_head,
                    c.conformal,
                    c.adaptive_entropy,
                    c.ent_coef,
                    c.detach_uncertainty,
                )
            })
            .collect();
        assert_eq!(
            switches,
            vec![
                (false, false, false, 0.0, false),
                (false, false, false, 0.05, false),
                (true, false, true, 0.0, false),
                (true, true, false, 0.0, false),
                (true, true, true, 0.0, false),
                (true, true, true, 0.0, true),
            ]
        );
        assert!(runs.iter().all(|r| r.config.env == "Pendulum-v1"));
    }

    #[test]
    fn plans_are_seed_major_with_unique_ids_and_the_override() {
        let runs = plan(Experiment::Table3, 2, Some(4096)).unwrap();
        assert_eq!(runs.len(), 2 * 5 * 3);
        assert!(runs[..15].iter().all(|r| r.config.seed == 0));
        assert_eq!(runs[0].id, "CartPole-v1.ppo.s0");
        assert_eq!(runs[1].id, "CartPole-v1.cp-ppo.s0");
        let mut ids: Vec<_> = runs.iter().map(|r| &r.id).collect();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), runs.len());
        assert!(runs.iter().all(|r| r.config.total_steps == 4096));
        let alphas: Vec<_> = plan(Experiment::Alpha, 1, None)
            .unwrap()
            .iter()
            .map(|r| r.config.alpha)
            .collect();
        assert_eq!(alphas, ALPHAS);
    }

    #[test]
    fn the_matched_entropy_baseline_is_ppo_with_c2_plus_the_envs_mean_beta() {
        let runs = plan(Experiment::Table3, 1, None).unwrap();
        for (env, beta) in MEAN_BETA {
            let config = |key: &str| {
                &runs
                    .iter()
                    .find(|r| r.config.env == env && r.variant == key)
                    .unwrap()
                    .config
            };
            let (ppo, matched) = (config("ppo"), config("ppo-matched-entropy"));
            assert_eq!(matched.ent_coef, ppo.ent_coef + beta, "{env}");
            assert_eq!(matched.algorithm, Algorithm::Ppo);
            let reset = TrainConfig {
                ent_coef: ppo.ent_coef,
                ..matched.clone()
            };
            assert_eq!(&reset, ppo, "{env}: only ent_coef differs");
        }
    }

    /// MEAN_BETA is a measurement: it must match the committed CP-PPO curves it came from.
    #[test]
    fn mean_beta_matches_the_committed_table3_curves() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results/table3/curves");
        for (env, beta) in MEAN_BETA {
            let per_seed: Vec<f64> = (0..10)
                .map(|seed| {
                    let path = dir.join(format!("{env}.cp-ppo.s{seed}.jsonl"));
                    let text = std::fs::read_to_string(&path).unwrap();
                    let betas: Vec<f64> = text
                        .lines()
                        .filter_map(|l| {
                            let v: serde_json::Value = serde_json::from_str(l).unwrap();
                            v["beta_mean"].as_f64()
                        })
                        .collect();
                    betas.iter().sum::<f64>() / betas.len() as f64
                })
                .collect();
            let measured = per_seed.iter().sum::<f64>() / per_seed.len() as f64;
            assert!(
                (measured - beta).abs() < 1e-5,
                "{env}: {measured} vs {beta}"
            );
        }
    }

    /// The specs are the experiments: every one parses, names its envs in [`Experiment::envs`]'
    /// order, holds the same variants (names and labels) on each env, and expands.
    #[test]
    fn every_committed_spec_is_a_sweep_of_the_experiments_envs() {
        for e in EXPERIMENTS {
            let specs = e.specs();
            let envs: Vec<_> = specs.iter().map(|s| s.base.env.clone().unwrap()).collect();
            assert_eq!(envs, e.envs(), "{e}");
            let names = |s: &SweepSpec| {
                s.variants
                    .iter()
                    .map(|v| (v.name.clone(), v.label.clone()))
                    .collect::<Vec<_>>()
            };
            for spec in &specs {
                assert_eq!(names(spec), names(&specs[0]), "{e}");
                assert_eq!(spec.expand().unwrap().len(), specs[0].variants.len());
            }
        }
        assert_eq!(Experiment::Table3.default_seeds(), 10);
        assert_eq!(Experiment::Table4.default_seeds(), 5);
        // The grids the plots draw on are the specs'.
        let values = |e: Experiment, field: &str| -> Vec<f64> {
            plan(e, 1, None)
                .unwrap()
                .iter()
                .filter(|r| r.config.env == e.envs()[0])
                .map(|r| {
                    serde_json::to_value(&r.config).unwrap()[field]
                        .as_f64()
                        .unwrap()
                })
                .collect()
        };
        assert_eq!(values(Experiment::Alpha, "alpha"), ALPHAS);
        assert_eq!(values(Experiment::Calibration, "alpha"), CALIBRATION_ALPHAS);
        let n_cals: Vec<f64> = N_CALS.iter().map(|&n| n as f64).collect();
        assert_eq!(values(Experiment::Ncal, "n_cal"), n_cals);
    }

    #[test]
    fn experiment_names_round_trip() {
        for e in EXPERIMENTS {
            assert_eq!(e.name().parse::<Experiment>().unwrap(), *e);
        }
        let err = "table9".parse::<Experiment>().unwrap_err();
        assert!(err.contains("table3") && err.contains("overhead"), "{err}");
    }

    /// The step sizes are chosen on seeds whose runs no other experiment reports.
    #[test]
    fn the_tuning_seeds_are_evaluated_nowhere_else() {
        let tuning = Experiment::CalibrationTuning.specs()[0].seeds.clone();
        for experiment in EXPERIMENTS {
            if *experiment == Experiment::CalibrationTuning {
                continue;
            }
            for spec in experiment.specs() {
                assert!(
                    spec.seeds.iter().all(|s| !tuning.contains(s)),
                    "{experiment} shares a seed with the tuning"
                );
            }
        }
        let runs = plan(Experiment::CalibrationTuning, 2, None).unwrap();
        assert!(runs.iter().all(|r| tuning.contains(&r.config.seed)));
    }
}
