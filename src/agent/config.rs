//! Training configuration: one serde struct shared by the CLI, the service and the experiments,
//! with the paper's per-environment presets (Table 2) as defaults.
//!
//! A run is described by a [`ConfigOverrides`] (every field optional, as a user types it) that
//! [`ConfigOverrides::resolve`] turns into a complete, validated [`TrainConfig`]: the preset of
//! the environment and algorithm, then each given field on top. A job posted over HTTP and a
//! `cp-ppo train` with the same fields therefore are the same run.

use serde::{Deserialize, Serialize};

use super::conformal::{CalibrationMode, CalibrationSet, CalibratorConfig};
use crate::env::{self, EnvError, EnvOptions};

/// How q-hat follows the stream during training (agent::conformal has each one's guarantee).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, utoipa::ToSchema, Hash,
)]
#[serde(rename_all = "snake_case")]
pub enum Calibration {
    /// The paper: q-hat at the fixed level alpha over the calibration set, every N_update episodes.
    #[default]
    Window,
    /// Adaptive conformal inference as published (Gibbs & Candes 2021): the level alpha_t steps
    /// after every tuple by `aci_eta (alpha - err)`; long-run coverage holds on any stream.
    Aci,
    /// Quantile tracking (Angelopoulos, Candes & Tibshirani 2023) on the log-score: ln q steps
    /// after every tuple by `tracking_lr (err - alpha)`; long-run coverage, never infinite.
    QuantileTracking,
    /// The window's quantile, recomputed after every rollout, times a factor that steps once per
    /// rollout by `tracked_window_eta (err - alpha)`: q fixed within a rollout, as deployed.
    TrackedWindow,
    /// ACI fed the error a deployment sees: q fixed within a rollout, the level stepping once
    /// after it by `aci_rollout_eta (alpha - err)` on the rollout's miscoverage.
    AciPerRollout,
    /// Quantile tracking fed the error a deployment sees: q fixed within a rollout, ln q stepping
    /// once after it by `tracking_rollout_lr (err - alpha)`.
    QuantileTrackingPerRollout,
}

impl Calibration {
    pub const ALL: [Calibration; 6] = [
        Calibration::Window,
        Calibration::Aci,
        Calibration::QuantileTracking,
        Calibration::TrackedWindow,
        Calibration::AciPerRollout,
        Calibration::QuantileTrackingPerRollout,
    ];
}

impl CalibrationMode {
    /// The config's name of this mode, without its step size.
    pub fn kind(self) -> Calibration {
        match self {
            CalibrationMode::Window => Calibration::Window,
            CalibrationMode::Aci { .. } => Calibration::Aci,
            CalibrationMode::QuantileTracking { .. } => Calibration::QuantileTracking,
            CalibrationMode::TrackedWindow { .. } => Calibration::TrackedWindow,
            CalibrationMode::AciPerRollout { .. } => Calibration::AciPerRollout,
            CalibrationMode::QuantileTrackingPerRollout { .. } => {
                Calibration::QuantileTrackingPerRollout
            }
        }
    }
}

/// PPO or CP-PPO. They share one code path; the algorithm only picks the defaults of the
/// ablation switches (paper Table 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, utoipa::ToSchema)]
pub enum Algorithm {
    #[serde(rename = "ppo")]
    Ppo,
    #[default]
    #[serde(rename = "cp-ppo")]
    CpPpo,
}

impl Algorithm {
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Ppo => "ppo",
            Algorithm::CpPpo => "cp-ppo",
        }
    }
}

impl std::str::FromStr for Algorithm {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        match s {
            "ppo" => Ok(Algorithm::Ppo),
            "cp-ppo" | "cpppo" | "cp_ppo" => Ok(Algorithm::CpPpo),
            other => Err(ConfigError::Invalid {
                field: "algorithm",
                message: format!("unknown algorithm '{other}'; allowed: ppo, cp-ppo"),
            }),
        }
    }
}

/// The env seeds of a run's evaluation episodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum EvalSeeds {
    /// Episode i of seed s resets with s + 10^6 + i: seeds s and s + 1 share all start states
    /// but one, so their rewards are not independent samples. What runs stored before
    /// `eval_seeds` existed were evaluated with.
    #[default]
    Shared,
    /// Seed s has its own block: episode i resets with 10^6 + s 2^20 + i (wrapping), disjoint
    /// from every other seed's for seeds below 2^44 (`eval_episodes` is at most 10,000 < 2^20).
    Disjoint,
}

impl EvalSeeds {
    /// The reset seed of evaluation episode 0 of the run seeded `seed`; episode i adds i.
    pub fn base(self, seed: u64) -> u64 {
        const OFFSET: u64 = 1_000_000;
        match self {
            EvalSeeds::Shared => seed.wrapping_add(OFFSET),
            EvalSeeds::Disjoint => OFFSET.wrapping_add(seed.wrapping_mul(1 << 20)),
        }
    }
}

/// The burn backend that runs the networks, chosen at run time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    /// burn-flex: single-threaded, the lowest per-op overhead at these network sizes.
    #[default]
    Flex,
    /// burn-ndarray: deprecated upstream, kept for comparison (needs the `ndarray` feature).
    Ndarray,
}

/// Defines [`TrainConfig`] and [`ConfigOverrides`] from one list of fields, so that a field
/// added to the config is an override and applied by [`ConfigOverrides::resolve`] at once.
/// A field's plain attributes (its doc, a rename) go to both structs; `@config #[...]` only to
/// the config, `@overrides #[...]` only to the overrides (whose fields are all `Option`).
macro_rules! config_fields {
    ($(
        $(#[$both:meta])*
        $(@config #[$config:meta])*
        $(@overrides #[$overrides:meta])*
        $field:ident: $ty:ty,
    )*) => {
        /// A complete, validated training configuration. Names follow Stable-Baselines3.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
        #[serde(deny_unknown_fields)]
        pub struct TrainConfig {
            $($(#[$both])* $(#[$config])* pub $field: $ty,)*
        }

        /// Every field of [`TrainConfig`] as optional: what a user posts or types. A field not
        /// given takes the preset of the env and algorithm.
        #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
        #[serde(deny_unknown_fields)]
        pub struct ConfigOverrides {
            $($(#[$both])* $(#[$overrides])* pub $field: Option<$ty>,)*
        }

        impl ConfigOverrides {
            /// Writes every given field over `config`.
            fn apply_to(&self, config: &mut TrainConfig) {
                $(if let Some(value) = &self.$field {
                    config.$field = value.clone();
                })*
            }
        }
    };
}

config_fields! {
    env: String,
    /// Keyword arguments of `gymnasium.make(env, **env_options)`, e.g. `{"continuous": true}` for
    /// LunarLander-v3; empty for Gymnasium's defaults.
    @config #[serde(default, skip_serializing_if = "EnvOptions::is_empty")]
    @config #[schema(value_type = Object)]
    @overrides #[schema(value_type = Option<Object>)]
    env_options: EnvOptions,
    algorithm: Algorithm,
    // Every u64: not int64's range, which utoipa's format would state.
    #[schema(format = "uint64", minimum = 0, maximum = 18446744073709551615_u64)]
    seed: u64,
    total_steps: u64,
    // --- PPO (Table 2, upper half) ---
    learning_rate: f64,
    gamma: f64,
    gae_lambda: f64,
    clip_range: f64,
    vf_coef: f64,
    ent_coef: f64,
    n_epochs: usize,
    batch_size: usize,
    hidden_dim: usize,
    n_envs: usize,
    n_steps: usize,
    max_grad_norm: f64,
    normalize_advantage: bool,
    // --- CP-PPO (Table 2, lower half) ---
    /// Miscoverage rate: the intervals target 1 - alpha coverage.
    alpha: f64,
    /// lambda of eq. 6: the scale of the adaptive entropy bonus.
    #[serde(rename = "lambda")]
    exploration_lambda: f64,
    n_cal: usize,
    n_min: usize,
    n_update: usize,
    calibration: Calibration,
    /// Which tuples form the calibration set: the paper's FIFO tail or a spread over the rollout.
    @config #[serde(default)]
    calibration_set: CalibrationSet,
    /// ACI's step size eta, per tuple; used only with `calibration = "aci"`.
    aci_eta: f64,
    /// Quantile tracking's step of ln q, per tuple; used only with
    /// `calibration = "quantile_tracking"`.
    @config #[serde(default = "default_tracking_lr")]
    tracking_lr: f64,
    /// The tracked window's step of ln c per unit of a rollout's miscoverage; used only with
    /// `calibration = "tracked_window"`.
    @config #[serde(default = "default_tracked_window_eta")]
    tracked_window_eta: f64,
    /// The per-rollout ACI's step of the level per rollout; used only with
    /// `calibration = "aci_per_rollout"`.
    @config #[serde(default = "default_aci_rollout_eta")]
    aci_rollout_eta: f64,
    /// The per-rollout quantile tracking's step of ln q per unit of a rollout's miscoverage; used
    /// only with `calibration = "quantile_tracking_per_rollout"`.
    @config #[serde(default = "default_tracking_rollout_lr")]
    tracking_rollout_lr: f64,
    /// Also score every other calibration (method and set) on this run's stream, reported side by
    /// side in the summary's `calibrations`. The training is the same: the others only watch.
    @config #[serde(default)]
    compare_calibrations: bool,
    // --- ablation switches (Table 4) ---
    uncertainty_head: bool,
    conformal: bool,
    adaptive_entropy: bool,
    /// The uncertainty head reads the critic's features detached: L_UNC trains the head only.
    @config #[serde(default)]
    detach_uncertainty: bool,
    // --- evaluation protocol (paper 5.1) ---
    /// Number of evaluations over the run: one every floor(total_steps / n_evaluations) steps.
    n_evaluations: usize,
    eval_episodes: usize,
    /// Which env seeds the evaluation episodes reset with. A config stored before it existed
    /// reads as `shared`, the protocol its run was evaluated with.
    @config #[serde(default)]
    eval_seeds: EvalSeeds,
    backend: BackendKind,
    // --- certified calibration of the final checkpoint (agent::certify) ---
    /// Calibration episodes M_cal run with the frozen final checkpoint before a service job
    /// succeeds; 0 skips the certification (then `/predict` serves the training window's q-hat).
    /// The preset's: 1000, or 500 on CartPole-v1, 200 on LunarLander-v3 and 300 on
    /// BipedalWalker-v3.
    @config #[serde(default = "default_certify_episodes")]
    certify_episodes: usize,
    /// Held-out episodes M_test that measure the certified coverage. The preset's: 500, or
    /// 250 on CartPole-v1, 100 on LunarLander-v3 and 150 on BipedalWalker-v3.
    @config #[serde(default = "default_certify_test_episodes")]
    certify_test_episodes: usize,
    /// Also certify the greedy policy (the deterministic action `/predict` returns) after the
    /// sampled one, with the same episode counts, before the job succeeds: twice the
    /// certification's time. The preset's: on for Pendulum-v1 and Acrobot-v1, where both fit
    /// in a quarter of the training, off elsewhere (`POST /jobs/{id}/calibrations` with
    /// `policy: greedy` certifies it later). A config stored before it existed reads as off.
    @config #[serde(default)]
    certify_greedy: bool,
}

/// What a config stored before the certification existed reads as.
fn default_certify_episodes() -> usize {
    CERTIFY_EPISODES.0
}

fn default_certify_test_episodes() -> usize {
    CERTIFY_EPISODES.1
}

// The presets' step sizes of the online calibrations: what `cp-ppo reproduce
// calibration_tuning` chose (results/calibration_tuning/summary.md; a test checks they agree) on
// seeds 100-101, which no reported experiment runs, every env at alpha = 0.1: the step meeting
// the calibration comparison's goal in the most runs and sets, the narrower among equals. The
// per-tuple methods chose the smallest step tried, 50 times below Gibbs & Candes' 0.005: as
// deployed (q fixed within a rollout) they do best when they barely move.
const TUNED_ACI_ETA: f64 = 0.0001;
const TUNED_TRACKING_LR: f64 = 0.001;
/// A rollout that misses twice as often as asked (0.2 at alpha = 0.1) widens the next one's
/// intervals by e^0.4 = 49%.
const TUNED_TRACKED_WINDOW_ETA: f64 = 4.0;
const TUNED_ACI_ROLLOUT_ETA: f64 = 0.05;
const TUNED_TRACKING_ROLLOUT_LR: f64 = 8.0;

/// What a config stored before `tracking_lr` existed reads as: the step it ran with.
fn default_tracking_lr() -> f64 {
    0.1
}

/// What a config stored before `tracked_window_eta` existed reads as: the step it ran with.
fn default_tracked_window_eta() -> f64 {
    2.0
}

fn default_aci_rollout_eta() -> f64 {
    TUNED_ACI_ROLLOUT_ETA
}

fn default_tracking_rollout_lr() -> f64 {
    TUNED_TRACKING_ROLLOUT_LR
}

// Limits of a certification (`agent::certify`), checked here with the rest of a config.

/// The continuation stops once gamma^k falls below this: the rewards left out weigh at most
/// 1e-4 / (1 - gamma) times the largest reward.
pub const RETURN_TOLERANCE: f64 = 1e-4;

/// The largest discount a checkpoint can be certified at: its continuation is 92,099 steps,
/// and at gamma = 1 a never-ending env (Pendulum) would never stop.
pub const MAX_GAMMA: f64 = 0.9999;

/// Most episodes of one certification, calibration and test each.
pub const MAX_EPISODES: usize = 100_000;

/// Steps of continuation from a state: the first k with gamma^k < [`RETURN_TOLERANCE`].
pub fn horizon(gamma: f64) -> Result<usize, String> {
    if !(gamma > 0.0 && gamma <= MAX_GAMMA) {
        return Err(format!(
            "gamma {gamma} cannot be certified: the return-to-go is continued until gamma^k < \
             {RETURN_TOLERANCE}, which needs gamma in (0, {MAX_GAMMA}]"
        ));
    }
    Ok((RETURN_TOLERANCE.ln() / gamma.ln()).floor() as usize + 1)
}

/// A configuration that cannot run, with the field and the allowed values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("unknown environment '{0}'; allowed: {allowed}, or a registered remote env", allowed = PRESET_ENVS.join(", "))]
    UnknownEnv(String),
    #[error("missing field 'env'; allowed: {allowed}, or a registered remote env", allowed = PRESET_ENVS.join(", "))]
    MissingEnv,
    #[error("invalid {field}: {message}")]
    Invalid {
        field: &'static str,
        message: String,
    },
}

/// One environment's row of the paper's Table 2: the hyperparameters its presets take (the
/// rest are shared by every env).
struct Table2Row {
    env: &'static str,
    learning_rate: f64,
    gamma: f64,
    gae_lambda: f64,
    ent_coef: f64,
    n_epochs: usize,
    batch_size: usize,
    n_envs: usize,
    n_steps: usize,
    total_steps: u64,
    /// lambda of eq. 6.
    exploration_lambda: f64,
    /// The certification of the final checkpoint: (M_cal, M_test) episodes (see
    /// [`CERTIFY_EPISODES`]).
    certify: (usize, usize),
    /// Whether the final checkpoint's greedy policy is certified too, by default: where both
    /// certifications together stay within a quarter of the training (see [`TABLE_2`]).
    certify_greedy: bool,
}

/// M_cal = 1000, M_test = 500 where they cost the training little (Pendulum-v1, Acrobot-v1: at
/// most 6% of their presets' training time, `cp-ppo reproduce certified`): the coverage
/// conditional on the calibration draw then has a standard deviation of about 0.01 at
/// alpha = 0.1 (Beta(901, 100)), the upper bound 1 - alpha + 1/(n + 1) is within 0.001, and the
/// measured test coverage's 95% interval is about +-0.027 wide.
const CERTIFY_EPISODES: (usize, usize) = (1000, 500);

/// Fewer where 1000 + 500 episodes cost more than a quarter of the training (0.29-0.42 on
/// CartPole, whose balancing policies play 1,417 steps an episode against a 200,000-step
/// training; 0.6-0.7 on BipedalWalker; 1.2-2 on LunarLander, whose continuation is 9,206 steps
/// at gamma 0.999). At M_cal = 500 the conditional coverage's standard deviation is 0.013 at
/// alpha = 0.1 (Beta(451, 50)) and the upper bound 1 - alpha + 0.002; at 300, 0.017 and
/// + 0.0033; at 200, 0.021 and + 0.005 (docs/RESULTS.md measures them).
const CART_POLE_CERTIFY: (usize, usize) = (500, 250);
const LUNAR_LANDER_CERTIFY: (usize, usize) = (200, 100);
const BIPEDAL_WALKER_CERTIFY: (usize, usize) = (300, 150);

/// Both policies are certified by default on Pendulum-v1 and Acrobot-v1, whose sampled
/// certification costs 4-5% of the training (`cp-ppo reproduce certified`): the greedy one
/// plays as many episodes again, 8-10% for both. Not on CartPole-v1 (17-21% for one),
/// BipedalWalker-v3 (18-22%) or LunarLander-v3 (above a quarter already), nor on a remote env,
/// whose cost nobody has measured: `certify_greedy: true` asks for it there.
const TABLE_2: [Table2Row; 5] = [
    Table2Row {
        env: "CartPole-v1",
        learning_rate: 2.5e-4,
        gamma: 0.99,
        gae_lambda: 0.95,
        ent_coef: 0.01,
        n_epochs: 4,
        batch_size: 64,
        n_envs: 1,
        n_steps: 2048,
        total_steps: 200_000,
        exploration_lambda: 0.05,
        certify: CART_POLE_CERTIFY,
        certify_greedy: false,
    },
    Table2Row {
        env: "Pendulum-v1",
        learning_rate: 1e-3,
        gamma: 0.9,
        gae_lambda: 0.95,
        ent_coef: 0.0,
        n_epochs: 10,
        batch_size: 64,
        n_envs: 4,
        n_steps: 1024,
        total_steps: 100_000,
        exploration_lambda: 0.1,
        certify: CERTIFY_EPISODES,
        certify_greedy: true,
    },
    Table2Row {
        env: "Acrobot-v1",
        learning_rate: 2.5e-4,
        gamma: 0.99,
        gae_lambda: 0.95,
        ent_coef: 0.01,
        n_epochs: 4,
        batch_size: 64,
        n_envs: 1,
        n_steps: 2048,
        total_steps: 200_000,
        exploration_lambda: 0.1,
        certify: CERTIFY_EPISODES,
        certify_greedy: true,
    },
    Table2Row {
        env: "LunarLander-v3",
        learning_rate: 1e-3,
        gamma: 0.999,
        gae_lambda: 0.98,
        ent_coef: 0.0,
        n_epochs: 4,
        batch_size: 256,
        n_envs: 8,
        n_steps: 128,
        total_steps: 1_000_000,
        exploration_lambda: 0.05,
        certify: LUNAR_LANDER_CERTIFY,
        certify_greedy: false,
    },
    Table2Row {
        env: "BipedalWalker-v3",
        learning_rate: 3e-4,
        gamma: 0.99,
        gae_lambda: 0.95,
        ent_coef: 0.001,
        n_epochs: 10,
        batch_size: 64,
        n_envs: 4,
        n_steps: 2048,
        total_steps: 1_000_000,
        exploration_lambda: 0.1,
        certify: BIPEDAL_WALKER_CERTIFY,
        certify_greedy: false,
    },
];

/// A registered remote env's defaults: Stable-Baselines3's PPO defaults (learning rate 3e-4,
/// gamma 0.99, GAE lambda 0.95, no entropy bonus, 10 epochs of minibatches of 64 over a
/// 2048-step rollout), the rollout collected as 8 envs x 256 steps so that one round trip to
/// the env server steps 8 envs; lambda of eq. 6 as for most of Table 2.
const REMOTE_DEFAULTS: Table2Row = Table2Row {
    env: "",
    learning_rate: 3e-4,
    gamma: 0.99,
    gae_lambda: 0.95,
    ent_coef: 0.0,
    n_epochs: 10,
    batch_size: 64,
    n_envs: 8,
    n_steps: 256,
    total_steps: 200_000,
    exploration_lambda: 0.1,
    certify: CERTIFY_EPISODES,
    certify_greedy: false,
};

/// The environments that have a Table 2 preset, in the paper's order.
pub const PRESET_ENVS: [&str; TABLE_2.len()] = {
    let mut envs = [""; TABLE_2.len()];
    let mut i = 0;
    while i < envs.len() {
        envs[i] = TABLE_2[i].env;
        i += 1;
    }
    envs
};

/// Hard cap on one run's length, so a typo cannot occupy a worker for days.
pub const MAX_TOTAL_STEPS: u64 = 100_000_000;

impl TrainConfig {
    /// The paper's Table 2 preset for `env` and `algorithm`.
    pub fn preset(env: &str, algorithm: Algorithm) -> Result<TrainConfig, ConfigError> {
        match TABLE_2.iter().find(|row| row.env == env) {
            Some(row) => Ok(TrainConfig::from_row(row, env, algorithm)),
            None if env::remote::lookup(env).is_some() => {
                Ok(TrainConfig::remote_preset(env, algorithm))
            }
            None => Err(ConfigError::UnknownEnv(env.to_string())),
        }
    }

    /// The preset of a remote env: [`REMOTE_DEFAULTS`].
    pub fn remote_preset(env: &str, algorithm: Algorithm) -> TrainConfig {
        TrainConfig::from_row(&REMOTE_DEFAULTS, env, algorithm)
    }

    fn from_row(row: &Table2Row, env: &str, algorithm: Algorithm) -> TrainConfig {
        let cp = algorithm == Algorithm::CpPpo;
        TrainConfig {
            env: env.to_string(),
            env_options: EnvOptions::new(),
            algorithm,
            seed: 0,
            total_steps: row.total_steps,
            learning_rate: row.learning_rate,
            gamma: row.gamma,
            gae_lambda: row.gae_lambda,
            clip_range: 0.2,
            vf_coef: 0.5,
            ent_coef: row.ent_coef,
            n_epochs: row.n_epochs,
            batch_size: row.batch_size,
            hidden_dim: 64,
            n_envs: row.n_envs,
            n_steps: row.n_steps,
            max_grad_norm: 0.5,
            normalize_advantage: true,
            alpha: 0.1,
            exploration_lambda: row.exploration_lambda,
            n_cal: 500,
            n_min: 100,
            n_update: 15,
            calibration: Calibration::Window,
            calibration_set: CalibrationSet::Fifo,
            aci_eta: TUNED_ACI_ETA,
            tracking_lr: TUNED_TRACKING_LR,
            tracked_window_eta: TUNED_TRACKED_WINDOW_ETA,
            aci_rollout_eta: TUNED_ACI_ROLLOUT_ETA,
            tracking_rollout_lr: TUNED_TRACKING_ROLLOUT_LR,
            compare_calibrations: false,
            uncertainty_head: cp,
            conformal: cp,
            adaptive_entropy: cp,
            detach_uncertainty: false,
            n_evaluations: 20,
            eval_episodes: 10,
            eval_seeds: EvalSeeds::Disjoint,
            backend: BackendKind::default(),
            certify_episodes: row.certify.0,
            certify_test_episodes: row.certify.1,
            certify_greedy: row.certify_greedy,
        }
    }

    /// Env steps between two evaluations: floor(total_steps / n_evaluations), at least 1.
    pub fn eval_interval(&self) -> u64 {
        (self.total_steps / self.n_evaluations as u64).max(1)
    }

    /// Env steps collected per rollout (all envs together).
    pub fn rollout_size(&self) -> usize {
        self.n_steps * self.n_envs
    }

    /// Whether this run builds intervals and reports coverage at all. Vanilla PPO (no head,
    /// no calibration) has no interval to report.
    pub fn measures_coverage(&self) -> bool {
        self.uncertainty_head || self.conformal
    }

    /// The step size `calibration` runs with in this config; None for the window, which has none.
    pub fn calibration_step(&self, calibration: Calibration) -> Option<f64> {
        match calibration {
            Calibration::Window => None,
            Calibration::Aci => Some(self.aci_eta),
            Calibration::QuantileTracking => Some(self.tracking_lr),
            Calibration::TrackedWindow => Some(self.tracked_window_eta),
            Calibration::AciPerRollout => Some(self.aci_rollout_eta),
            Calibration::QuantileTrackingPerRollout => Some(self.tracking_rollout_lr),
        }
    }

    /// This config with the step size of every calibration it neither calibrates with nor
    /// compares set to 0: what is left is all that can change its run.
    pub fn without_unused_calibration_steps(mut self) -> TrainConfig {
        if self.compare_calibrations && self.measures_coverage() {
            return self;
        }
        let own = self.measures_coverage().then_some(self.calibration);
        for calibration in Calibration::ALL {
            if Some(calibration) != own
                && let Some(step) = self.calibration_step_mut(calibration)
            {
                *step = 0.0;
            }
        }
        self
    }

    /// [`TrainConfig::calibration_step`]'s field, to set: an exhaustive match, so a new
    /// calibration's step cannot be missed where the unused ones are zeroed.
    fn calibration_step_mut(&mut self, calibration: Calibration) -> Option<&mut f64> {
        match calibration {
            Calibration::Window => None,
            Calibration::Aci => Some(&mut self.aci_eta),
            Calibration::QuantileTracking => Some(&mut self.tracking_lr),
            Calibration::TrackedWindow => Some(&mut self.tracked_window_eta),
            Calibration::AciPerRollout => Some(&mut self.aci_rollout_eta),
            Calibration::QuantileTrackingPerRollout => Some(&mut self.tracking_rollout_lr),
        }
    }

    /// The calibrator's share of the config.
    pub fn calibrator_config(&self) -> CalibratorConfig {
        self.calibrator_config_for(self.calibration, self.calibration_set)
    }

    /// The calibrator of this run with another method and set (`compare_calibrations`).
    pub fn calibrator_config_for(
        &self,
        calibration: Calibration,
        set: CalibrationSet,
    ) -> CalibratorConfig {
        CalibratorConfig {
            alpha: self.alpha,
            n_cal: self.n_cal,
            n_min: self.n_min,
            n_update: self.n_update,
            mode: match calibration {
                Calibration::Window => CalibrationMode::Window,
                Calibration::Aci => CalibrationMode::Aci { eta: self.aci_eta },
                Calibration::QuantileTracking => CalibrationMode::QuantileTracking {
                    lr: self.tracking_lr,
                },
                Calibration::TrackedWindow => CalibrationMode::TrackedWindow {
                    eta: self.tracked_window_eta,
                },
                Calibration::AciPerRollout => CalibrationMode::AciPerRollout {
                    eta: self.aci_rollout_eta,
                },
                Calibration::QuantileTrackingPerRollout => {
                    CalibrationMode::QuantileTrackingPerRollout {
                        lr: self.tracking_rollout_lr,
                    }
                }
            },
            set,
            conformal: self.conformal,
        }
    }

    /// Checks every field against its allowed range; the message names the field and the range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !env::is_builtin(&self.env) && env::remote::lookup(&self.env).is_none() {
            return Err(ConfigError::UnknownEnv(self.env.clone()));
        }
        if let Err(e) = env::describe(&self.env, &self.env_options) {
            let message = match e {
                EnvError::BadOptions { message, .. } => message,
                other => other.to_string(),
            };
            return Err(ConfigError::Invalid {
                field: "env_options",
                message,
            });
        }
        for (field, value, range) in self.real_fields() {
            range.check(field, value)?;
        }
        for (field, value, min, max) in self.count_fields() {
            if !(min..=max).contains(&value) {
                return Err(ConfigError::Invalid {
                    field,
                    message: format!("{value} is outside the allowed range [{min}, {max}]"),
                });
            }
        }
        if !(1..=self.n_cal).contains(&self.n_min) {
            return Err(ConfigError::Invalid {
                field: "n_min",
                message: format!(
                    "{} must be in [1, n_cal = {}] (N_cal < N_min would never calibrate)",
                    self.n_min, self.n_cal
                ),
            });
        }
        if self.certify_episodes > 0 {
            horizon(self.gamma).map_err(|message| ConfigError::Invalid {
                field: "gamma",
                message: format!("{message} (or set certify_episodes = 0)"),
            })?;
        }
        if self.adaptive_entropy && !self.uncertainty_head {
            return Err(ConfigError::Invalid {
                field: "adaptive_entropy",
                message: "needs uncertainty_head = true (beta(s) is built from sigma(s), eq. 6)"
                    .to_string(),
            });
        }
        Ok(())
    }
}

impl TrainConfig {
    /// The real fields, each with its value and allowed range.
    fn real_fields(&self) -> [(&'static str, f64, Real); 14] {
        [
            ("learning_rate", self.learning_rate, Real::above(0.0, 1.0)),
            ("gamma", self.gamma, Real::above(0.0, 1.0)),
            ("gae_lambda", self.gae_lambda, Real::within(0.0, 1.0)),
            ("clip_range", self.clip_range, Real::between(0.0, 1.0)),
            ("alpha", self.alpha, Real::between(0.0, 1.0)),
            ("vf_coef", self.vf_coef, Real::within(0.0, 100.0)),
            ("ent_coef", self.ent_coef, Real::within(0.0, 10.0)),
            ("lambda", self.exploration_lambda, Real::within(0.0, 10.0)),
            (
                "max_grad_norm",
                self.max_grad_norm,
                Real::between(0.0, f64::INFINITY),
            ),
            ("aci_eta", self.aci_eta, Real::above(0.0, 1.0)),
            ("tracking_lr", self.tracking_lr, Real::above(0.0, 10.0)),
            (
                "tracked_window_eta",
                self.tracked_window_eta,
                Real::above(0.0, 100.0),
            ),
            // A step above 1 may move the level past [0, 1] in one rollout, and back.
            (
                "aci_rollout_eta",
                self.aci_rollout_eta,
                Real::above(0.0, 10.0),
            ),
            (
                "tracking_rollout_lr",
                self.tracking_rollout_lr,
                Real::above(0.0, 100.0),
            ),
        ]
    }

    /// The integer fields, each with its value and allowed range [min, max].
    fn count_fields(&self) -> [(&'static str, u64, u64, u64); 12] {
        [
            ("total_steps", self.total_steps, 1, MAX_TOTAL_STEPS),
            ("n_epochs", self.n_epochs as u64, 1, 100),
            ("hidden_dim", self.hidden_dim as u64, 1, 4096),
            ("n_envs", self.n_envs as u64, 1, 256),
            ("n_steps", self.n_steps as u64, 1, 1_000_000),
            // SB3 warns below 2 (advantage normalisation of one sample is undefined).
            (
                "batch_size",
                self.batch_size as u64,
                2,
                (self.rollout_size() as u64).max(2),
            ),
            ("n_cal", self.n_cal as u64, 1, 1_000_000),
            ("n_update", self.n_update as u64, 1, 1_000_000),
            ("n_evaluations", self.n_evaluations as u64, 1, 10_000),
            ("eval_episodes", self.eval_episodes as u64, 1, 10_000),
            (
                "certify_episodes",
                self.certify_episodes as u64,
                0,
                MAX_EPISODES as u64,
            ),
            (
                "certify_test_episodes",
                self.certify_test_episodes as u64,
                0,
                MAX_EPISODES as u64,
            ),
        ]
    }
}

/// The range of a numeric field that does not depend on the rest of the config, as the OpenAPI
/// schema states it (so that generated clients check it): what [`TrainConfig::validate`]
/// enforces, read from the same tables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldRange {
    pub field: &'static str,
    pub low: f64,
    /// Whether `low` itself is allowed.
    pub low_in: bool,
    /// None: bounded by another field only (batch_size by the rollout, n_min by n_cal).
    pub high: Option<f64>,
    pub high_in: bool,
    /// A count: its values are integers.
    pub integer: bool,
}

/// Every numeric field's fixed range.
pub fn field_ranges() -> Vec<FieldRange> {
    // The fixed bounds are the same in every config; a preset has the fields to read them from.
    let any = TrainConfig::preset("CartPole-v1", Algorithm::CpPpo).expect("a preset");
    let reals = any.real_fields().map(|(field, _, r)| FieldRange {
        field,
        low: r.low,
        low_in: r.low_in,
        high: r.high.is_finite().then_some(r.high),
        high_in: r.high_in,
        integer: false,
    });
    let counts = any.count_fields().map(|(field, _, min, max)| FieldRange {
        field,
        low: min as f64,
        low_in: true,
        high: (field != "batch_size").then_some(max as f64),
        high_in: true,
        integer: true,
    });
    let n_min = FieldRange {
        field: "n_min",
        low: 1.0,
        low_in: true,
        high: None,
        high_in: true,
        integer: true,
    };
    reals.into_iter().chain(counts).chain([n_min]).collect()
}

/// The allowed range of a real field: finite, between `low` and `high`, each end in or out.
#[derive(Clone, Copy)]
struct Real {
    low: f64,
    low_in: bool,
    high: f64,
    high_in: bool,
}

impl Real {
    /// (low, high)
    const fn between(low: f64, high: f64) -> Real {
        Real {
            low,
            low_in: false,
            high,
            high_in: false,
        }
    }

    /// (low, high]
    const fn above(low: f64, high: f64) -> Real {
        Real {
            low,
            low_in: false,
            high,
            high_in: true,
        }
    }

    /// [low, high]
    const fn within(low: f64, high: f64) -> Real {
        Real {
            low,
            low_in: true,
            high,
            high_in: true,
        }
    }

    fn check(self, field: &'static str, value: f64) -> Result<(), ConfigError> {
        let above_low = if self.low_in {
            value >= self.low
        } else {
            value > self.low
        };
        let below_high = if self.high_in {
            value <= self.high
        } else {
            value < self.high
        };
        if value.is_finite() && above_low && below_high {
            return Ok(());
        }
        let (open, close) = (
            if self.low_in { '[' } else { '(' },
            if self.high_in { ']' } else { ')' },
        );
        Err(ConfigError::Invalid {
            field,
            message: format!(
                "{value} is outside the allowed range {open}{}, {}{close}",
                self.low, self.high
            ),
        })
    }
}

impl ConfigOverrides {
    /// The preset for the env and algorithm with every given field on top, validated.
    pub fn resolve(&self) -> Result<TrainConfig, ConfigError> {
        let env = self.env.as_deref().ok_or(ConfigError::MissingEnv)?;
        let mut c = TrainConfig::preset(env, self.algorithm.unwrap_or_default())?;
        self.apply_to(&mut c);
        c.validate()?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What the OpenAPI schema states of each field is what validation does at both ends.
    #[test]
    fn every_stated_range_is_the_one_validation_enforces() {
        let counts: Vec<&str> = TrainConfig::preset("CartPole-v1", Algorithm::CpPpo)
            .unwrap()
            .count_fields()
            .iter()
            .map(|(field, ..)| *field)
            .chain(["n_min"])
            .collect();
        let accepts = |field: &str, value: f64| {
            // A base in which each field alone decides: n_min and batch_size at their least, no
            // certification (which bounds gamma further).
            let mut body = serde_json::json!({"env": "CartPole-v1", "n_min": 1,
                "batch_size": 2, "certify_episodes": 0});
            body[field] = if counts.contains(&field) {
                serde_json::json!(value as i64)
            } else {
                serde_json::json!(value)
            };
            serde_json::from_value::<ConfigOverrides>(body)
                .ok()
                .is_some_and(|o| o.resolve().is_ok())
        };
        for range in field_ranges() {
            let field = range.field;
            let step = |x: f64| {
                if counts.contains(&field) {
                    1.0
                } else {
                    x.abs().max(1.0) * 1e-9
                }
            };
            let low = range.low;
            assert_eq!(accepts(field, low), range.low_in, "{field} at {low}");
            assert!(!accepts(field, low - step(low)), "{field} below {low}");
            assert!(accepts(field, low + step(low)), "{field} above {low}");
            if let Some(high) = range.high {
                assert_eq!(accepts(field, high), range.high_in, "{field} at {high}");
                assert!(!accepts(field, high + step(high)), "{field} above {high}");
                assert!(accepts(field, high - step(high)), "{field} below {high}");
            }
        }
        assert_eq!(
            field_ranges().len(),
            27,
            "every numeric field with a fixed bound"
        );
    }

    #[test]
    fn horizon_is_the_first_k_with_gamma_to_the_k_below_the_tolerance() {
        for gamma in [0.9, 0.99, 0.999] {
            let k = horizon(gamma).unwrap();
            assert!(gamma.powi(k as i32) < RETURN_TOLERANCE, "{gamma}");
            assert!(gamma.powi(k as i32 - 1) >= RETURN_TOLERANCE, "{gamma}");
        }
        assert_eq!(horizon(0.99), Ok(917));
        assert!(horizon(1.0).unwrap_err().contains("(0, 0.9999]"));
    }

    #[test]
    fn presets_follow_table_2() {
        let p = TrainConfig::preset("Pendulum-v1", Algorithm::CpPpo).unwrap();
        assert_eq!(
            (p.learning_rate, p.gamma, p.n_epochs, p.n_envs, p.n_steps),
            (1e-3, 0.9, 10, 4, 1024)
        );
        assert_eq!(
            (p.total_steps, p.exploration_lambda, p.ent_coef),
            (100_000, 0.1, 0.0)
        );
        let l = TrainConfig::preset("LunarLander-v3", Algorithm::Ppo).unwrap();
        assert_eq!(
            (l.gamma, l.gae_lambda, l.batch_size, l.n_envs, l.n_steps),
            (0.999, 0.98, 256, 8, 128)
        );
        assert!(!l.uncertainty_head && !l.conformal && !l.adaptive_entropy);
        for env in PRESET_ENVS {
            let c = TrainConfig::preset(env, Algorithm::CpPpo).unwrap();
            assert_eq!((c.alpha, c.n_cal, c.n_min, c.n_update), (0.1, 500, 100, 15));
            assert!(c.uncertainty_head && c.conformal && c.adaptive_entropy);
            c.validate().unwrap();
        }
    }

    #[test]
    fn every_registered_env_has_a_preset_and_no_preset_lacks_an_env() {
        let mut registered = env::ids().to_vec();
        let mut presets = PRESET_ENVS.to_vec();
        registered.sort_unstable();
        presets.sort_unstable();
        assert_eq!(registered, presets);
    }

    #[test]
    fn every_config_field_is_an_override_that_applies() {
        // A config unlike its preset in every field the range checks allow to differ.
        let mut config = TrainConfig::preset("Pendulum-v1", Algorithm::Ppo).unwrap();
        config.seed = 9;
        config.total_steps = 4096;
        config.learning_rate = 5e-4;
        config.gamma = 0.95;
        config.gae_lambda = 0.9;
        config.clip_range = 0.3;
        config.vf_coef = 0.7;
        config.ent_coef = 0.02;
        config.n_epochs = 3;
        config.batch_size = 32;
        config.hidden_dim = 16;
        config.n_envs = 2;
        config.n_steps = 256;
        config.max_grad_norm = 0.9;
        config.normalize_advantage = false;
        config.alpha = 0.2;
        config.exploration_lambda = 0.3;
        config.n_cal = 300;
        config.n_min = 50;
        config.n_update = 5;
        config.calibration = Calibration::TrackedWindow;
        config.calibration_set = CalibrationSet::Spread;
        config.aci_eta = 0.01;
        config.tracking_lr = 0.2;
        config.tracked_window_eta = 1.0;
        config.aci_rollout_eta = 0.3;
        config.tracking_rollout_lr = 1.5;
        config.compare_calibrations = true;
        config.uncertainty_head = true;
        config.conformal = true;
        config.detach_uncertainty = true;
        config.n_evaluations = 4;
        config.eval_episodes = 2;
        config.eval_seeds = EvalSeeds::Shared;
        config.backend = BackendKind::Ndarray;
        config.certify_episodes = 10;
        config.certify_test_episodes = 5;
        config.validate().unwrap();
        // The config's JSON read as overrides: every name is an override's (deny_unknown_fields).
        let overrides: ConfigOverrides =
            serde_json::from_value(serde_json::to_value(&config).unwrap()).unwrap();
        assert_eq!(overrides.resolve().unwrap(), config);
    }

    #[test]
    fn overrides_apply_field_by_field() {
        let o: ConfigOverrides = serde_json::from_str(
            r#"{"env": "CartPole-v1", "algorithm": "ppo", "seed": 7, "lambda": 0.2, "n_cal": 250}"#,
        )
        .unwrap();
        let c = o.resolve().unwrap();
        assert_eq!((c.seed, c.exploration_lambda, c.n_cal), (7, 0.2, 250));
        assert_eq!(c.learning_rate, 2.5e-4, "untouched fields keep the preset");
        assert_eq!(c.algorithm, Algorithm::Ppo);
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let err =
            serde_json::from_str::<ConfigOverrides>(r#"{"env": "CartPole-v1", "alpah": 0.1}"#)
                .unwrap_err();
        assert!(err.to_string().contains("alpah"), "{err}");
    }

    #[test]
    fn bad_values_name_the_field_and_range() {
        let bad = |json: &str| {
            serde_json::from_str::<ConfigOverrides>(json)
                .unwrap()
                .resolve()
                .unwrap_err()
                .to_string()
        };
        let e = bad(r#"{"env": "CartPole-v1", "alpha": 1.5}"#);
        assert!(e.contains("alpha") && e.contains("(0, 1)"), "{e}");
        let e = bad(r#"{"env": "CartPole-v1", "n_cal": 50, "n_min": 100}"#);
        assert!(e.contains("n_min") && e.contains("n_cal = 50"), "{e}");
        let e = bad(r#"{"env": "CartPole-v1", "total_steps": 0}"#);
        assert!(e.contains("total_steps"), "{e}");
        let e = bad(r#"{"env": "MountainCar-v0"}"#);
        assert!(
            e.contains("MountainCar-v0") && e.contains("CartPole-v1"),
            "{e}"
        );
        let e = bad(r#"{"env": "CartPole-v1", "learning_rate": 0.0}"#);
        assert!(e.contains("learning_rate") && e.contains("(0, 1]"), "{e}");
        let e = bad(r#"{"env": "CartPole-v1", "gae_lambda": 1.5}"#);
        assert!(e.contains("gae_lambda") && e.contains("[0, 1]"), "{e}");
        let e = bad(r#"{"env": "CartPole-v1", "max_grad_norm": -1.0}"#);
        assert!(e.contains("max_grad_norm") && e.contains("(0, inf)"), "{e}");
        let e = bad(r#"{"env": "CartPole-v1", "batch_size": 1}"#);
        assert!(e.contains("batch_size") && e.contains("[2, 2048]"), "{e}");
        let e = bad(r#"{"env": "Pendulum-v1", "algorithm": "ppo", "adaptive_entropy": true}"#);
        assert!(e.contains("uncertainty_head"), "{e}");
    }

    #[test]
    fn every_calibration_and_set_reaches_the_calibrator() {
        let c = TrainConfig::preset("CartPole-v1", Algorithm::CpPpo).unwrap();
        for calibration in Calibration::ALL {
            for set in CalibrationSet::ALL {
                let cal = c.calibrator_config_for(calibration, set);
                assert_eq!((cal.mode.kind(), cal.set), (calibration, set));
            }
        }
        let steps = |calibration| {
            c.calibrator_config_for(calibration, CalibrationSet::Fifo)
                .mode
        };
        assert_eq!(
            steps(Calibration::Aci),
            CalibrationMode::Aci { eta: c.aci_eta }
        );
        assert_eq!(
            steps(Calibration::QuantileTracking),
            CalibrationMode::QuantileTracking { lr: c.tracking_lr }
        );
        let bad = ConfigOverrides {
            env: Some("CartPole-v1".into()),
            tracking_lr: Some(0.0),
            ..Default::default()
        };
        assert!(matches!(
            bad.resolve(),
            Err(ConfigError::Invalid {
                field: "tracking_lr",
                ..
            })
        ));
    }

    /// A job stored before the calibration fields existed still reads, with their defaults.
    #[test]
    fn a_config_without_the_newer_fields_reads_with_their_defaults() {
        let c = TrainConfig::preset("Acrobot-v1", Algorithm::CpPpo).unwrap();
        let mut json = serde_json::to_value(&c).unwrap();
        let object = json.as_object_mut().unwrap();
        for field in [
            "calibration_set",
            "tracking_lr",
            "tracked_window_eta",
            "aci_rollout_eta",
            "tracking_rollout_lr",
            "compare_calibrations",
            "detach_uncertainty",
            "certify_greedy",
            "eval_seeds",
        ] {
            assert!(object.remove(field).is_some(), "{field}");
        }
        // A job stored before greedy certifications existed never asked for one, whatever its
        // env's preset now says; one stored before disjoint evaluation seeds was evaluated on
        // the shared ones; one stored before a step size existed ran with the step of then.
        assert!(c.certify_greedy, "Acrobot's preset certifies both policies");
        assert_eq!(c.eval_seeds, EvalSeeds::Disjoint);
        let stored = TrainConfig {
            certify_greedy: false,
            eval_seeds: EvalSeeds::Shared,
            tracking_lr: 0.1,
            tracked_window_eta: 2.0,
            ..c
        };
        assert_eq!(serde_json::from_value::<TrainConfig>(json).unwrap(), stored);
    }

    #[test]
    fn config_round_trips_through_json() {
        let c = TrainConfig::preset("Acrobot-v1", Algorithm::CpPpo).unwrap();
        let back: TrainConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(c, back);
    }

    #[test]
    fn every_seed_evaluates_on_its_own_block() {
        let episodes = 10_000;
        let block = |seed: u64| {
            let base = EvalSeeds::Disjoint.base(seed);
            base..base + episodes
        };
        for (a, b) in [(0, 1), (1, 2), (7, 8), (0, (1 << 44) - 1)] {
            let (a, b) = (block(a), block(b));
            assert!(
                a.end <= b.start || b.end <= a.start,
                "{a:?} and {b:?} overlap"
            );
        }
        // The protocol of the runs stored before: seeds s and s + 1 share 9 of 10 episodes.
        assert_eq!(EvalSeeds::Shared.base(3), 1_000_003);
        assert_eq!(EvalSeeds::Shared.base(4), EvalSeeds::Shared.base(3) + 1);
    }

    #[test]
    fn only_a_calibration_in_use_keeps_its_step_size() {
        let window = TrainConfig::preset("CartPole-v1", Algorithm::CpPpo).unwrap();
        let retuned = TrainConfig {
            tracked_window_eta: 0.5,
            aci_eta: 0.5,
            ..window.clone()
        };
        assert_eq!(
            window.clone().without_unused_calibration_steps(),
            retuned.clone().without_unused_calibration_steps()
        );
        let tracked = |c: &TrainConfig| TrainConfig {
            calibration: Calibration::TrackedWindow,
            ..c.clone()
        };
        assert_ne!(
            tracked(&window).without_unused_calibration_steps(),
            tracked(&retuned).without_unused_calibration_steps()
        );
        let comparing = |c: &TrainConfig| TrainConfig {
            compare_calibrations: true,
            ..c.clone()
        };
        assert_ne!(
            comparing(&window).without_unused_calibration_steps(),
            comparing(&retuned).without_unused_calibration_steps(),
            "a comparison runs every calibration"
        );
    }
}
