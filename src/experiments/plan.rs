//! What each experiment runs: the grid of (environment, variant, seed) as complete configs.
//!
//! Every variant is a [`ConfigOverrides`] on top of the Table 2 preset, so an experiment's run
//! and a `cp-ppo train` / `POST /jobs` with the same fields are the same run. Ablations are
//! configuration switches, never forks (docs/ARCHITECTURE.md).

use crate::agent::config::Calibration;
use crate::agent::config::PRESET_ENVS;
use crate::agent::{Algorithm, ConfigError, ConfigOverrides, TrainConfig};

/// One of the paper's experiments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    /// Table 3 (and Figures 3, 7): PPO vs CP-PPO on all five environments.
    Table3,
    /// Table 4: the five ablation variants on Pendulum-v1.
    Table4,
    /// Table 5 and Figure 5: miscoverage rate alpha on Pendulum-v1.
    Alpha,
    /// Figure 6: calibration window size N_cal on Pendulum-v1.
    Ncal,
    /// Section 5.7: wall-clock overhead of CP-PPO over PPO, interleaved pairs.
    Overhead,
    /// Not in the paper: the fixed calibration window against adaptive conformal inference
    /// (ACI), which steers alpha_t by the coverage it observes out of sample.
    Calibration,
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
            Experiment::Certified => "certified",
        }
    }

    /// Seeds per configuration when none are asked for: the paper's 10 (section 5.1) for
    /// Table 3 and 5 for Table 4; the paper does not say for the sweeps, we take 3; the
    /// overhead takes 3 interleaved pairs.
    pub fn default_seeds(self) -> usize {
        match self {
            Experiment::Table3 => 10,
            Experiment::Table4 => 5,
            Experiment::Alpha
            | Experiment::Ncal
            | Experiment::Overhead
            | Experiment::Calibration
            | Experiment::Certified => 3,
        }
    }

    /// The environments it runs on, in the paper's order.
    pub fn envs(self) -> &'static [&'static str] {
        match self {
            Experiment::Table3 | Experiment::Overhead | Experiment::Certified => &PRESET_ENVS,
            Experiment::Table4 | Experiment::Alpha | Experiment::Ncal => &["Pendulum-v1"],
            Experiment::Calibration => &["CartPole-v1", "Pendulum-v1", "Acrobot-v1"],
        }
    }

    /// The configurations compared, in table order.
    pub fn variants(self) -> Vec<Variant> {
        let algo = |algorithm| ConfigOverrides {
            algorithm: Some(algorithm),
            ..Default::default()
        };
        let cp = || algo(Algorithm::CpPpo);
        match self {
            Experiment::Table3 | Experiment::Overhead | Experiment::Certified => vec![
                Variant::new("ppo", "PPO", algo(Algorithm::Ppo)),
                Variant::new("cp-ppo", "CP-PPO", cp()),
            ],
            Experiment::Table4 => vec![
                Variant::new("v1-vanilla", "(1) Vanilla PPO", algo(Algorithm::Ppo)),
                Variant::new(
                    "v2-high-entropy",
                    "(2) PPO + high entropy (c2 = 0.05)",
                    ConfigOverrides {
                        ent_coef: Some(0.05),
                        ..algo(Algorithm::Ppo)
                    },
                ),
                Variant::new(
                    "v3-uncertainty-only",
                    "(3) Uncertainty head + adaptive entropy, no conformal (q = 1)",
                    ConfigOverrides {
                        conformal: Some(false),
                        ..cp()
                    },
                ),
                Variant::new(
                    "v4-no-adaptive",
                    "(4) CP-PPO without adaptive entropy",
                    ConfigOverrides {
                        adaptive_entropy: Some(false),
                        ..cp()
                    },
                ),
                Variant::new("v5-full", "(5) CP-PPO full", cp()),
            ],
            Experiment::Alpha => ALPHAS
                .iter()
                .map(|&alpha| {
                    Variant::new(
                        &format!("alpha-{alpha}"),
                        &format!("alpha = {alpha}"),
                        ConfigOverrides {
                            alpha: Some(alpha),
                            ..cp()
                        },
                    )
                })
                .collect(),
            Experiment::Ncal => N_CALS
                .iter()
                .map(|&n_cal| {
                    Variant::new(
                        &format!("ncal-{n_cal}"),
                        &format!("N_cal = {n_cal}"),
                        ConfigOverrides {
                            n_cal: Some(n_cal),
                            ..cp()
                        },
                    )
                })
                .collect(),
            Experiment::Calibration => vec![
                Variant::new("window", "fixed window", cp()),
                Variant::new(
                    "aci",
                    "ACI",
                    ConfigOverrides {
                        calibration: Some(Calibration::Aci),
                        ..cp()
                    },
                ),
            ],
        }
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
    pub overrides: ConfigOverrides,
}

impl Variant {
    fn new(key: &str, label: &str, overrides: ConfigOverrides) -> Variant {
        Variant {
            key: key.to_string(),
            label: label.to_string(),
            overrides,
        }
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

/// The runs of `experiment` with seeds 0..seeds, seed-major (every configuration of seed 0
/// first), so an interrupted experiment leaves balanced groups and the overhead's PPO and
/// CP-PPO runs of a pair sit next to each other. `total_steps` overrides every preset.
pub fn plan(
    experiment: Experiment,
    seeds: usize,
    total_steps: Option<u64>,
) -> Result<Vec<RunSpec>, ConfigError> {
    let variants = experiment.variants();
    let mut runs = Vec::new();
    for seed in 0..seeds as u64 {
        for env in experiment.envs() {
            for variant in &variants {
                let config = ConfigOverrides {
                    env: Some(env.to_string()),
                    seed: Some(seed),
                    total_steps,
                    ..variant.overrides.clone()
                }
                .resolve()?;
                runs.push(RunSpec {
                    id: format!("{env}.{}.s{seed}", variant.key),
                    variant: variant.key.clone(),
                    config,
                    certify: experiment == Experiment::Certified,
                });
            }
        }
    }
    Ok(runs)
}

#[cfg(test)]
mod tests {
    use super::*;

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
                )
            })
            .collect();
        assert_eq!(
            switches,
            vec![
                (false, false, false, 0.0),
                (false, false, false, 0.05),
                (true, false, true, 0.0),
                (true, true, false, 0.0),
                (true, true, true, 0.0),
            ]
        );
        assert!(runs.iter().all(|r| r.config.env == "Pendulum-v1"));
    }

    #[test]
    fn plans_are_seed_major_with_unique_ids_and_the_override() {
        let runs = plan(Experiment::Table3, 2, Some(4096)).unwrap();
        assert_eq!(runs.len(), 2 * 5 * 2);
        assert!(runs[..10].iter().all(|r| r.config.seed == 0));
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
    fn experiment_names_round_trip() {
        for e in EXPERIMENTS {
            assert_eq!(e.name().parse::<Experiment>().unwrap(), *e);
        }
        let err = "table9".parse::<Experiment>().unwrap_err();
        assert!(err.contains("table3") && err.contains("overhead"), "{err}");
    }
}
