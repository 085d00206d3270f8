//! Certified calibration of a frozen checkpoint: split conformal prediction on i.i.d. episodes,
//! which gives the interval a finite-sample guarantee (docs/ARCHITECTURE.md, "The interval's
//! target, and its two calibrations").
//!
//! **Target.** For a state s, G(s) = sum_k gamma^k r_{t+k}: the discounted return-to-go of the
//! episode continued from s with actions *sampled* from the checkpoint's policy (Gaussian actions
//! clipped to the bounds, as in training). It is not cut by the env's time limit (with SB3's
//! time-limit bootstrap that is what V(s) estimates): the episode goes on past the limit until it
//! terminates or gamma^k < 1e-4.
//!
//! **Procedure.** With the checkpoint frozen, every episode starts from a fresh seed and draws
//! one state uniformly among its steps inside the time limit. The first `episodes` give the
//! calibration scores |G - V| / max(sigma, 1e-6) (sigma = 1 without an uncertainty head: plain
//! absolute-residual split conformal), q-hat is their k-th smallest with
//! k = ceil((1 - alpha)(n + 1)); the next `test_episodes` measure the coverage on held-out states.
//!
//! **Guarantee.** The episodes are i.i.d., so calibration and test states are exchangeable and
//! P(G(s) in [V(s) - q sigma(s), V(s) + q sigma(s)]) is in [1 - alpha, 1 - alpha + 1/(n + 1)],
//! marginally over one state drawn uniformly per episode among its steps inside the time limit
//! and over the calibration draw. States collected along trajectories (every step of an
//! episode) weigh long episodes more than that: the guarantee is not stated for them.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use statrs::distribution::{Beta, Binomial, ContinuousCDF, DiscreteCDF};

use super::checkpoint::Checkpoint;
use super::config::{MAX_EPISODES, TrainConfig, horizon};
use super::conformal::{self, conformal_rank, floored_sigma};
use super::device::device_for;
use super::error::TrainError;
use super::model::{HostActor, HostCritic, PolicyKind, env_action, sample_action};
use super::mondrian::Groups;
use super::score::{IntervalScale, ScoreChoice};
use super::stop::StopSignal;
use crate::env::{Action, EnvBatch, EnvError, EnvOptions, LaneStep};
use crate::experiments::inference::holm;

/// Calibration episodes of an on-demand certification of a run that skipped its own.
pub const DEFAULT_EPISODES: usize = 1000;

/// States the critic scores in one pass.
const CRITIC_BATCH: usize = 4096;

/// How many episodes to run, from which seed, and under which policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CertifyOptions {
    /// Calibration episodes M_cal (one state each).
    pub episodes: usize,
    /// Held-out test episodes M_test that measure the coverage.
    pub test_episodes: usize,
    /// Seeds every episode's env reset and action draws; any seed, independent of training's.
    pub seed: u64,
    /// The policy the episodes are played with, and so the policy the intervals are for.
    /// Certifications stored before it was kept are `sampled`.
    #[serde(default)]
    pub policy: CertifiedPolicy,
    /// A Mondrian certification: each group of states gets its own q-hat and its own
    /// guarantee (agent::mondrian). The episodes are the same; only their reading differs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<Groups>,
    /// The conformal score the intervals are served with (agent::score); `sigma`, the
    /// paper's, in certifications stored before the choice existed.
    #[serde(default)]
    pub score: ScoreChoice,
}

/// Which policy a certification plays, and so what its interval is for: G(s) when the episode
/// continues from s under that policy.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum CertifiedPolicy {
    /// Actions sampled from the policy's distribution (Gaussian samples clipped to the
    /// action bounds), as in training.
    #[default]
    Sampled,
    /// The deterministic action `/predict` returns: the most probable one (discrete) or the
    /// mean clipped to the bounds (continuous), as a deployment that acts greedily runs it.
    Greedy,
}

impl CertifiedPolicy {
    /// The API's name (`sampled`, `greedy`), without serializing: `/predict` writes it into
    /// every response's `Served-By` header.
    pub fn as_str(self) -> &'static str {
        match self {
            CertifiedPolicy::Sampled => "sampled",
            CertifiedPolicy::Greedy => "greedy",
        }
    }
}

impl std::fmt::Display for CertifiedPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl CertifyOptions {
    /// The certification a run of `config` takes of its final checkpoint (None when
    /// `certify_episodes` is 0), seeded like the run: its episodes draw from streams no part
    /// of the training uses (see [`episode_rng`]).
    pub fn of_run(config: &TrainConfig) -> Option<CertifyOptions> {
        (config.certify_episodes > 0).then_some(CertifyOptions {
            episodes: config.certify_episodes,
            test_episodes: config.certify_test_episodes,
            seed: config.seed,
            policy: CertifiedPolicy::Sampled,
            groups: None,
            score: ScoreChoice::Sigma,
        })
    }

    /// An on-demand certification of a checkpoint of `config`'s run: the run's own options,
    /// or [`DEFAULT_EPISODES`] calibration episodes for a run that skipped its own, of the
    /// sampled policy; each field given overrides.
    pub fn asked(
        config: &TrainConfig,
        episodes: Option<usize>,
        test_episodes: Option<usize>,
        seed: Option<u64>,
        policy: Option<CertifiedPolicy>,
    ) -> CertifyOptions {
        CertifyOptions {
            episodes: episodes.unwrap_or(match config.certify_episodes {
                0 => DEFAULT_EPISODES,
                n => n,
            }),
            test_episodes: test_episodes.unwrap_or(config.certify_test_episodes),
            seed: seed.unwrap_or(config.seed),
            policy: policy.unwrap_or_default(),
            groups: None,
            score: ScoreChoice::Sigma,
        }
    }

    /// Checks the episode counts: a message naming the field and the range.
    pub fn validate(&self) -> Result<(), String> {
        for (field, value, min) in [
            ("episodes", self.episodes, 1),
            ("test_episodes", self.test_episodes, 0),
        ] {
            if !(min..=MAX_EPISODES).contains(&value) {
                return Err(format!(
                    "{field}: {value} is outside the allowed range [{min}, {MAX_EPISODES}]"
                ));
            }
        }
        match &self.groups {
            Some(_) if self.score != ScoreChoice::Sigma => {
                Err("groups: the groups are bins of sigma(s), which needs the sigma score".into())
            }
            Some(groups) => groups.validate(self.episodes),
            None => Ok(()),
        }
    }
}

/// One drawn state: what the checkpoint predicted for it and what the episode then returned.
/// A diverged network's NaN is stored as `null` and read back as NaN, so it stays readable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DrawnState {
    /// V(s).
    #[serde(with = "non_finite_as_null")]
    pub value: f64,
    /// sigma(s), or 1 for a run without an uncertainty head.
    #[serde(with = "non_finite_as_null")]
    pub sigma: f64,
    /// G(s), the discounted return-to-go (see the module's target).
    #[serde(with = "non_finite_as_null")]
    pub target: f64,
    /// The state's step in its episode (0: the reset state).
    pub step: usize,
}

impl DrawnState {
    /// eq. 4's score |G - V| / max(sigma, 1e-6); a NaN anywhere (a diverged network) never
    /// conforms (`f64::max` would floor a NaN sigma to 1e-6).
    pub fn score(&self) -> f64 {
        conformal::score(self.value, self.target, self.sigma)
    }
}

/// A finished certification: every drawn state, so that any alpha can be served exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certification {
    pub options: CertifyOptions,
    /// The discount of the returns (the run's gamma).
    pub gamma: f64,
    /// Whether sigma(s) came from the uncertainty head (else 1: constant-width intervals).
    pub uncertainty_head: bool,
    /// The calibration states, in episode order.
    pub calibration: Vec<DrawnState>,
    /// The held-out test states, in episode order.
    pub test: Vec<DrawnState>,
    /// The test states' observations, as the agent sees them, in the order of `test`: what the
    /// conditional coverage bins by feature (empty in certifications stored before they were
    /// kept). The calibration states' are not kept: nothing reads them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub test_observations: Vec<Vec<f32>>,
    /// Env steps played, continuations included.
    pub env_steps: u64,
    /// Wall time of the certification.
    pub seconds: f64,
    /// Seconds spent inside the env's resets and steps, summed over the threads: the part of
    /// `seconds` that is the env's own speed (0 in certifications stored before it was kept).
    #[serde(default)]
    pub env_seconds: f64,
    /// The largest reward magnitude of every step played, continuations included (None in
    /// certifications stored before it was kept).
    #[serde(default)]
    pub max_abs_reward: Option<f64>,
}

/// A certification read at one miscoverage rate: q-hat and the measured test coverage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CertifiedLevel {
    pub alpha: f64,
    /// The k-th smallest calibration score, k = ceil((1 - alpha)(n + 1)); None when k > n (too
    /// few episodes for this alpha: only the whole line is certain).
    pub q_hat: Option<f64>,
    /// Calibration episodes.
    pub n: usize,
    /// Test episodes.
    pub test_n: usize,
    /// Fraction of the test states whose G fell in their interval (None without test episodes).
    pub test_coverage: Option<f64>,
    /// 95% Clopper-Pearson interval of the test coverage.
    pub test_coverage_low: Option<f64>,
    pub test_coverage_high: Option<f64>,
    /// Median interval width 2 q sigma(s) over the test states.
    pub median_width: Option<f64>,
    /// The guarantee given this calibration, not only on average over calibrations: with
    /// probability 0.95 over the draw of the n calibration episodes, the coverage of this
    /// interval is at least this (the 5% quantile of Beta(k, n + 1 - k), which the coverage
    /// given the calibration follows); None when q-hat is infinite (the coverage is 1).
    #[serde(default)]
    pub coverage_at_95_confidence: Option<f64>,
    /// What the targets leave out: each G is the return-to-go continued for the horizon H at
    /// which gamma^H first falls below 1e-4, so the rewards after it are cut, and they add at
    /// most gamma^H max|r| / (1 - gamma), max|r| the largest reward magnitude the
    /// certification saw (an estimate: a larger reward it never saw is not bounded). When it
    /// is not small beside the interval's width, the cut matters.
    /// None for certifications stored before the rewards' magnitude was kept.
    #[serde(default)]
    pub continuation_tail: Option<f64>,
}

/// The test coverage within one bin of the test states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CoverageBin {
    /// The binned quantity's smallest and largest value in the bin.
    pub low: f64,
    pub high: f64,
    /// Test states in the bin.
    pub n: usize,
    pub coverage: f64,
    /// 95% Clopper-Pearson interval of the bin's coverage.
    pub coverage_low: f64,
    pub coverage_high: f64,
    /// The exact one-sided binomial p-value of "this bin's coverage is at least 1 - alpha":
    /// small when the bin's misses are too many to be chance (None in tables stored before it
    /// was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_below_target: Option<f64>,
    /// That p-value Holm-adjusted over every bin of the table, so that a table of many bins
    /// does not find a weak one by chance alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_below_target_holm: Option<f64>,
}

/// The test coverage by bins of one coordinate of the observation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct FeatureCoverage {
    /// The coordinate's index in the observation as the agent sees it (a Discrete
    /// observation one-hot).
    pub feature: usize,
    pub bins: Vec<CoverageBin>,
}

/// Where the marginal guarantee may hide a weak spot: the test coverage by decile of sigma(s),
/// by decile of the state's step in its episode and by quintile of each state feature
/// (equal-count bins that never split equal values, so a feature of few values gets a bin per
/// value), and the worst bin. Only the marginal coverage is guaranteed; a bin's coverage is a
/// measurement, with its interval and a test against the target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ConditionalCoverage {
    pub alpha: f64,
    pub by_sigma: Vec<CoverageBin>,
    pub by_step: Vec<CoverageBin>,
    /// One entry per coordinate of the observation (empty for certifications stored before
    /// their test states' observations were kept).
    #[serde(default)]
    pub by_feature: Vec<FeatureCoverage>,
    /// The bin of lowest coverage, of any binning (`by`: "sigma", "step" or "feature").
    pub worst_by: String,
    /// The worst bin's feature, when it is a feature's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worst_feature: Option<usize>,
    pub worst: CoverageBin,
    /// Bins whose Holm-adjusted p-value is below 0.05: where the coverage is shown to fall
    /// short of 1 - alpha, every bin of the table considered together.
    #[serde(default)]
    pub undercovered_bins: usize,
}

/// Bins of the conditional coverage by sigma and by step.
const CONDITIONAL_BINS: usize = 10;

/// Bins per state feature: fewer than by sigma, as an observation has many features and every
/// bin is one more comparison against the target.
const FEATURE_BINS: usize = 5;

/// The family-wise level of the conditional table's test against the target.
const UNDERCOVERAGE_LEVEL: f64 = 0.05;

/// `sorted` (ascending by `key`) cut into at most `count` bins of about equal counts, each cut
/// moved past a run of equal keys so that no value lies in two bins.
fn equal_count_bins<T>(sorted: &[T], count: usize, key: impl Fn(&T) -> f64) -> Vec<&[T]> {
    let count = count.min(sorted.len());
    let mut bins = Vec::with_capacity(count);
    let mut start = 0;
    for i in 1..=count {
        let mut end = (i * sorted.len() / count).max(start);
        while end < sorted.len() && end > 0 && key(&sorted[end]) == key(&sorted[end - 1]) {
            end += 1;
        }
        if end > start {
            bins.push(&sorted[start..end]);
            start = end;
        }
    }
    bins
}

/// The calibration scores sorted once, so that any alpha is a lookup.
#[derive(Debug, Clone, PartialEq)]
pub struct CertifiedQuantiles {
    sorted: Vec<f64>,
    test: Vec<DrawnState>,
    continuation_tail: Option<f64>,
}

impl Certification {
    /// The quantile table of this certification.
    pub fn quantiles(&self) -> CertifiedQuantiles {
        CertifiedQuantiles::of(
            &self.calibration,
            self.test.clone(),
            self.continuation_tail(),
        )
    }

    /// q-hat and test coverage at `alpha`.
    pub fn level(&self, alpha: f64) -> CertifiedLevel {
        self.quantiles().level(alpha)
    }

    /// gamma^H max|r| / (1 - gamma): see [`CertifiedLevel::continuation_tail`].
    pub fn continuation_tail(&self) -> Option<f64> {
        let horizon = horizon(self.gamma).ok()?;
        let max_abs_reward = self.max_abs_reward?;
        Some(self.gamma.powi(horizon as i32) * max_abs_reward / (1.0 - self.gamma))
    }

    /// The test coverage at `alpha` by decile of sigma(s), of the step and by quintile of each
    /// feature of the observation (None without test states).
    pub fn conditional(&self, alpha: f64) -> Option<ConditionalCoverage> {
        let q = self.quantiles().q_hat(alpha);
        let covered = |s: &DrawnState| q.is_none_or(|q| s.score() <= q);
        let bins = |count: usize, key: &dyn Fn(usize) -> f64| -> Vec<CoverageBin> {
            let mut states: Vec<usize> = (0..self.test.len()).collect();
            states.sort_by(|&a, &b| key(a).total_cmp(&key(b)));
            equal_count_bins(&states, count, |&i| key(i))
                .into_iter()
                .filter_map(|bin| {
                    let hits = bin.iter().filter(|&&i| covered(&self.test[i])).count();
                    let (low, high) = clopper_pearson(hits, bin.len(), 0.05)?;
                    let p = Binomial::new(1.0 - alpha, bin.len() as u64)
                        .ok()?
                        .cdf(hits as u64);
                    Some(CoverageBin {
                        low: key(*bin.first()?),
                        high: key(*bin.last()?),
                        n: bin.len(),
                        coverage: hits as f64 / bin.len() as f64,
                        coverage_low: low,
                        coverage_high: high,
                        p_below_target: Some(p),
                        p_below_target_holm: None,
                    })
                })
                .collect()
        };
        let mut by_sigma = bins(CONDITIONAL_BINS, &|i| self.test[i].sigma);
        let mut by_step = bins(CONDITIONAL_BINS, &|i| self.test[i].step as f64);
        // Observations for every test state, all of one width, or no feature bins at all.
        let width = self.test_observations.first().map_or(0, Vec::len);
        let features = if self.test_observations.len() == self.test.len()
            && self.test_observations.iter().all(|o| o.len() == width)
        {
            width
        } else {
            0
        };
        let mut by_feature: Vec<FeatureCoverage> = (0..features)
            .map(|feature| FeatureCoverage {
                feature,
                bins: bins(FEATURE_BINS, &|i| {
                    f64::from(self.test_observations[i][feature])
                }),
            })
            .collect();
        let mut table: Vec<&mut CoverageBin> = by_sigma
            .iter_mut()
            .chain(by_step.iter_mut())
            .chain(by_feature.iter_mut().flat_map(|f| f.bins.iter_mut()))
            .collect();
        let p: Vec<f64> = table
            .iter()
            .map(|b| b.p_below_target.unwrap_or(f64::NAN))
            .collect();
        for (bin, adjusted) in table.iter_mut().zip(holm(&p)) {
            bin.p_below_target_holm = Some(adjusted);
        }
        let undercovered_bins = table
            .iter()
            .filter(|b| {
                b.p_below_target_holm
                    .is_some_and(|p| p < UNDERCOVERAGE_LEVEL)
            })
            .count();
        let (worst_by, worst_feature, worst) = by_sigma
            .iter()
            .map(|b| ("sigma", None, b))
            .chain(by_step.iter().map(|b| ("step", None, b)))
            .chain(
                by_feature
                    .iter()
                    .flat_map(|f| f.bins.iter().map(|b| ("feature", Some(f.feature), b))),
            )
            .min_by(|a, b| a.2.coverage.total_cmp(&b.2.coverage))?;
        Some(ConditionalCoverage {
            alpha,
            worst_by: worst_by.to_string(),
            worst_feature,
            worst: worst.clone(),
            undercovered_bins,
            by_sigma,
            by_step,
            by_feature,
        })
    }

    /// The same episodes scored with sigma = 1: the constant-width interval of plain split
    /// conformal, for comparing against the sigma-shaped one at equal certified coverage.
    pub fn constant_width(&self) -> Certification {
        self.rescaled(IntervalScale::Constant).into_owned()
    }
}

impl CertifiedQuantiles {
    /// The table of `calibration`'s scores, to be read on `test`.
    pub(super) fn of(
        calibration: &[DrawnState],
        test: Vec<DrawnState>,
        continuation_tail: Option<f64>,
    ) -> CertifiedQuantiles {
        let mut sorted: Vec<f64> = calibration.iter().map(DrawnState::score).collect();
        sorted.sort_by(f64::total_cmp);
        CertifiedQuantiles {
            sorted,
            test,
            continuation_tail,
        }
    }

    /// The calibration scores, ascending.
    pub fn sorted_scores(&self) -> &[f64] {
        &self.sorted
    }

    /// q-hat at `alpha` (None when k > n, i.e. infinite).
    pub fn q_hat(&self, alpha: f64) -> Option<f64> {
        let k = conformal_rank(self.sorted.len(), alpha);
        (1..=self.sorted.len())
            .contains(&k)
            .then(|| self.sorted[k - 1])
            .filter(|q| q.is_finite())
    }

    /// Calibration episodes.
    pub fn n(&self) -> usize {
        self.sorted.len()
    }

    pub fn level(&self, alpha: f64) -> CertifiedLevel {
        let q_hat = self.q_hat(alpha);
        let test_n = self.test.len();
        // Without a finite q-hat the interval is the whole line: it covers every state.
        let covered = self
            .test
            .iter()
            .filter(|s| q_hat.is_none_or(|q| s.score() <= q))
            .count();
        let (low, high) = clopper_pearson(covered, test_n, 0.05).unzip();
        let median_width = q_hat.and_then(|q| {
            let mut widths: Vec<f64> = self
                .test
                .iter()
                .map(|s| 2.0 * q * floored_sigma(s.sigma))
                .collect();
            median(&mut widths)
        });
        CertifiedLevel {
            alpha,
            q_hat,
            n: self.n(),
            test_n,
            test_coverage: (test_n > 0).then(|| covered as f64 / test_n as f64),
            test_coverage_low: low,
            test_coverage_high: high,
            median_width,
            coverage_at_95_confidence: q_hat
                .and_then(|_| coverage_given_calibration(self.n(), alpha, 0.05)),
            continuation_tail: self.continuation_tail,
        }
    }
}

/// The coverage that a split-conformal interval from `n` calibration scores at `alpha` reaches
/// with probability `1 - delta` over the calibration draw: the `delta` quantile of
/// Beta(k, n + 1 - k), k = ceil((1 - alpha)(n + 1)), the coverage's law given the calibration
/// for exchangeable continuous scores (Vovk 2012; Angelopoulos and Bates 2021, section 3.2).
/// None when k > n (no finite interval).
pub fn coverage_given_calibration(n: usize, alpha: f64, delta: f64) -> Option<f64> {
    let k = super::conformal::conformal_rank(n, alpha);
    (1..=n).contains(&k).then_some(())?;
    Beta::new(k as f64, (n + 1 - k) as f64)
        .ok()
        .map(|beta| beta.inverse_cdf(delta))
}

pub(super) fn median(xs: &mut [f64]) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    xs.sort_by(f64::total_cmp);
    let mid = xs.len() / 2;
    Some(if xs.len() % 2 == 1 {
        xs[mid]
    } else {
        0.5 * (xs[mid - 1] + xs[mid])
    })
}

/// The exact (Clopper-Pearson) `1 - level` interval of a binomial proportion `successes / n`.
pub fn clopper_pearson(successes: usize, n: usize, level: f64) -> Option<(f64, f64)> {
    if n == 0 || successes > n {
        return None;
    }
    let (x, n) = (successes as f64, n as f64);
    let quantile = |a: f64, b: f64, p: f64| Beta::new(a, b).map(|beta| beta.inverse_cdf(p)).ok();
    let low = if successes == 0 {
        Some(0.0)
    } else {
        quantile(x, n - x + 1.0, level / 2.0)
    };
    let high = if successes as f64 == n {
        Some(1.0)
    } else {
        quantile(x + 1.0, n - x, 1.0 - level / 2.0)
    };
    low.zip(high)
}

/// Why a certification did not finish.
#[derive(Debug, thiserror::Error)]
pub enum CertifyError {
    #[error(transparent)]
    Train(#[from] TrainError),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("invalid certification: {0}")]
    Invalid(String),
}

/// The frozen policy and critic of a checkpoint, and how to play its env.
pub struct FrozenPolicy {
    actor: HostActor,
    /// The critic as `/predict` runs it, so that a served V(s) and sigma(s) are the certified
    /// ones bit for bit.
    critic: HostCritic,
    policy: PolicyKind,
    env: String,
    env_options: EnvOptions,
    gamma: f64,
    uncertainty_head: bool,
}

impl FrozenPolicy {
    pub fn from_checkpoint(checkpoint: &Checkpoint) -> Result<FrozenPolicy, TrainError> {
        let config = checkpoint.config();
        let device = device_for(config.backend)?;
        let (model, spec) = checkpoint.load_model(&device)?;
        Ok(FrozenPolicy {
            actor: model.host_actor(),
            critic: model.host_critic(),
            policy: spec.policy,
            env: config.env.clone(),
            env_options: config.env_options.clone(),
            gamma: config.gamma,
            uncertainty_head: spec.uncertainty_head,
        })
    }

    /// Runs the certification on `threads` threads, each playing [`LANES`] episodes in lock
    /// step (one batched actor forward a step; one round trip a step for a remote env). The
    /// result does not depend on the threads or the lanes: every episode has its own seeded
    /// stream, and a row of a batched forward is the row's own forward. `progress` is called
    /// with the episodes done; any stop raised on `stop` ends it within a step and returns None
    /// (a certification has no resumable state: it is run again whole).
    pub fn certify(
        &self,
        options: &CertifyOptions,
        threads: usize,
        stop: &StopSignal,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Option<Certification>, CertifyError> {
        self.certify_in_lanes(options, threads, LANES, stop, progress)
    }

    fn certify_in_lanes(
        &self,
        options: &CertifyOptions,
        threads: usize,
        lanes: usize,
        stop: &StopSignal,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Option<Certification>, CertifyError> {
        options.validate().map_err(CertifyError::Invalid)?;
        let horizon = horizon(self.gamma).map_err(CertifyError::Invalid)?;
        let started = Instant::now();
        let total = options.episodes + options.test_episodes;
        let next = AtomicUsize::new(0);
        let done = AtomicUsize::new(0);
        let threads = threads.clamp(1, total.max(1));
        let lanes = lanes.min(total.div_ceil(threads)).max(1);
        let play = || -> Result<(Vec<(usize, Draw)>, Duration), CertifyError> {
            let mut batch = EnvBatch::new(&self.env, &self.env_options, lanes)?;
            let episodes = || {
                let episode = next.fetch_add(1, Ordering::Relaxed);
                (episode < total && !stop.is_raised()).then_some(episode)
            };
            let finished = || {
                progress(done.fetch_add(1, Ordering::Relaxed) + 1);
            };
            Ok(self.play(&mut batch, horizon, options, episodes, stop, finished)?)
        };
        let played = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..threads).map(|_| scope.spawn(play)).collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                .collect::<Result<Vec<_>, _>>()
        })?;
        let env_seconds = played.iter().map(|(_, env)| env.as_secs_f64()).sum();
        let mut draws: Vec<(usize, Draw)> = played.into_iter().flat_map(|(d, _)| d).collect();
        if stop.is_raised() {
            return Ok(None);
        }
        draws.sort_by_key(|(episode, _)| *episode);
        let env_steps = draws.iter().map(|(_, d)| d.steps).sum();
        let max_abs_reward = draws
            .iter()
            .map(|(_, d)| d.max_abs_reward)
            .fold(0.0, f64::max);
        let test_observations = draws[options.episodes.min(draws.len())..]
            .iter()
            .map(|(_, d)| d.state.clone())
            .collect();
        let mut states = self.score(draws.into_iter().map(|(_, d)| d).collect());
        let test = states.split_off(options.episodes);
        Ok(Some(Certification {
            options: *options,
            gamma: self.gamma,
            uncertainty_head: self.uncertainty_head,
            calibration: states,
            test,
            test_observations,
            env_steps,
            seconds: started.elapsed().as_secs_f64(),
            env_seconds,
            max_abs_reward: Some(max_abs_reward),
        }))
    }

    /// What a deployment that feeds back realized returns sees, drawn as a certification
    /// draws: `episodes` episodes from `seed`, one state drawn uniformly per episode, with its
    /// realized discounted return-to-go G. On the env made with `env_options` (the
    /// checkpoint's own when None), so that a drifted world (another gravity, wind) can be
    /// played against the certified one. One thread.
    pub fn realized_returns(
        &self,
        env_options: Option<&EnvOptions>,
        episodes: usize,
        seed: u64,
        policy: CertifiedPolicy,
    ) -> Result<Vec<(Vec<f32>, f64)>, CertifyError> {
        let horizon = horizon(self.gamma).map_err(CertifyError::Invalid)?;
        let env_options = env_options.unwrap_or(&self.env_options);
        let mut batch = EnvBatch::new(&self.env, env_options, LANES.min(episodes).max(1))?;
        let mut next = 0..episodes;
        let options = CertifyOptions {
            episodes,
            test_episodes: 0,
            seed,
            policy,
            groups: None,
            score: ScoreChoice::Sigma,
        };
        let (mut draws, _) = self.play(
            &mut batch,
            horizon,
            &options,
            || next.next(),
            &StopSignal::default(),
            || {},
        )?;
        draws.sort_by_key(|(episode, _)| *episode);
        Ok(draws
            .into_iter()
            .map(|(_, d)| (d.state, d.target))
            .collect())
    }

    /// Plays the episodes `episodes` hands out, in the batch's lanes in lock step, until it
    /// hands out none or `stop` is raised. Each episode is played with sampled actions up to
    /// termination or the time limit, a state is drawn uniformly among those steps, and the
    /// episode is continued past the limit for its return-to-go (the env steps on past its
    /// limit as Gymnasium's does), up to the drawn step plus `horizon` or termination.
    fn play(
        &self,
        batch: &mut EnvBatch,
        horizon: usize,
        options: &CertifyOptions,
        mut episodes: impl FnMut() -> Option<usize>,
        stop: &StopSignal,
        mut finished: impl FnMut(),
    ) -> Result<(Vec<(usize, Draw)>, Duration), EnvError> {
        let limit = batch.max_episode_steps();
        let mut in_env = Duration::ZERO;
        let mut lanes: Vec<Option<Lane>> = (0..batch.len()).map(|_| None).collect();
        let mut parked = vec![false; lanes.len()];
        let mut draws = Vec::new();
        loop {
            // Every free lane takes the next episode; one that gets none is parked, for good.
            let (mut resets, mut parking) = (Vec::new(), Vec::new());
            for (index, lane) in lanes.iter_mut().enumerate() {
                if lane.is_some() || parked[index] {
                    continue;
                }
                match episodes() {
                    Some(episode) => {
                        let mut rng = episode_rng(options.seed, episode);
                        resets.push((index, rng.random()));
                        *lane = Some(Lane::new(episode, rng, limit));
                    }
                    None => {
                        parked[index] = true;
                        parking.push(index);
                    }
                }
            }
            let entered = Instant::now();
            batch.park(&parking)?;
            if !resets.is_empty() {
                for (&(index, _), obs) in resets.iter().zip(batch.reset(&resets)?) {
                    if let Some(lane) = &mut lanes[index] {
                        lane.obs = obs;
                    }
                }
            }
            in_env += entered.elapsed();
            let live: Vec<usize> = (0..lanes.len()).filter(|&i| lanes[i].is_some()).collect();
            if live.is_empty() || stop.is_raised() {
                return Ok((draws, in_env));
            }
            let mut rows = Vec::new();
            for &i in &live {
                let lane = lanes[i].as_mut().expect("a live lane");
                if lane.drawn.is_none() {
                    lane.visited.extend_from_slice(&lane.obs);
                }
                rows.extend_from_slice(&lane.obs);
            }
            let heads = self.actor.policy(&rows, live.len());
            let head_dim = heads.len() / live.len();
            let actions: Vec<Vec<f32>> = live
                .iter()
                .enumerate()
                .map(|(k, &i)| {
                    let lane = lanes[i].as_mut().expect("a live lane");
                    let head = &heads[k * head_dim..(k + 1) * head_dim];
                    sample_action(
                        &self.policy,
                        head,
                        &self.actor.log_std,
                        options.policy == CertifiedPolicy::Greedy,
                        &mut lane.rng,
                    )
                    .env_action
                })
                .collect();
            let stepped: Vec<(usize, Action<'_>)> = live
                .iter()
                .zip(&actions)
                .map(|(&i, a)| (i, env_action(&self.policy, a)))
                .collect();
            let entered = Instant::now();
            let steps = batch.step(&stepped)?;
            in_env += entered.elapsed();
            for (&i, step) in live.iter().zip(steps) {
                let lane = lanes[i].as_mut().expect("a live lane");
                if let Some(draw) = lane.stepped(step, limit, horizon, self.gamma) {
                    draws.push((lane.episode, draw));
                    lanes[i] = None;
                    finished();
                }
            }
        }
    }

    /// V and sigma of the drawn states, a chunk at a time (a chunk's hidden activations are
    /// what the pass holds).
    fn score(&self, draws: Vec<Draw>) -> Vec<DrawnState> {
        let mut states = Vec::with_capacity(draws.len());
        for chunk in draws.chunks(CRITIC_BATCH) {
            let rows: Vec<f32> = chunk.iter().flat_map(|d| d.state.iter().copied()).collect();
            let (values, sigmas) = self.critic.values(&rows, chunk.len());
            states.extend(chunk.iter().enumerate().map(|(i, d)| DrawnState {
                value: values[i] as f64,
                sigma: sigmas.as_ref().map_or(1.0, |s| s[i] as f64),
                target: d.target,
                step: d.index,
            }));
        }
        states
    }
}

/// Serde for an f64 that a diverged network may have made NaN or infinite: JSON has neither, so
/// it is written `null` (as serde_json would anyway) and read back as NaN instead of failing.
mod non_finite_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        v.is_finite().then_some(*v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// A drawn state before the critic has seen it.
#[derive(Debug, Clone, PartialEq)]
struct Draw {
    state: Vec<f32>,
    /// Its step in the episode.
    index: usize,
    target: f64,
    /// Steps the episode was played for, continuation included.
    steps: u64,
    /// The largest |reward| of those steps.
    max_abs_reward: f64,
}

/// Certification episodes a thread plays in lock step.
pub const LANES: usize = 16;

/// An episode in play in one lane of a batch.
struct Lane {
    episode: usize,
    rng: ChaCha8Rng,
    obs: Vec<f32>,
    /// The observations inside the time limit, flat: the states one is drawn from.
    visited: Vec<f32>,
    rewards: Vec<f64>,
    /// The drawn step, once the episode has left the time limit (or terminated in it).
    drawn: Option<usize>,
}

impl Lane {
    fn new(episode: usize, rng: ChaCha8Rng, limit: usize) -> Lane {
        Lane {
            episode,
            rng,
            obs: Vec::new(),
            visited: Vec::new(),
            rewards: Vec::with_capacity(limit),
            drawn: None,
        }
    }

    /// Takes a step's outcome; the episode's draw once it is over.
    fn stepped(
        &mut self,
        step: LaneStep,
        limit: usize,
        horizon: usize,
        gamma: f64,
    ) -> Option<Draw> {
        self.rewards.push(step.reward);
        self.obs = step.obs;
        let played = self.rewards.len();
        if self.drawn.is_none() && (step.terminated || played >= limit) {
            self.drawn = Some(self.rng.random_range(0..played));
        }
        let t = self.drawn?;
        if !step.terminated && played < t + horizon {
            return None;
        }
        // Every step inside the limit visited one observation.
        let dim = self.visited.len() / played.min(limit);
        let end = played.min(t + horizon);
        let target = self.rewards[t..end]
            .iter()
            .rev()
            .fold(0.0, |g, r| r + gamma * g);
        Some(Draw {
            state: self.visited[t * dim..(t + 1) * dim].to_vec(),
            index: t,
            target,
            steps: played as u64,
            max_abs_reward: self.rewards.iter().fold(0.0, |m, r| m.max(r.abs())),
        })
    }
}

/// Episode `episode`'s own stream: its env seed, state draw and actions, whatever thread plays it.
/// Streams with the top bit set: training, its envs and its evaluations all draw from stream 0
/// of their seeds, so a certification seeded like its run still draws fresh numbers.
fn episode_rng(seed: u64, episode: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((1 << 63) | episode as u64);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names written without serde are the ones the API reads.
    #[test]
    fn a_policy_is_named_as_it_is_serialized() {
        for policy in [CertifiedPolicy::Sampled, CertifiedPolicy::Greedy] {
            assert_eq!(policy.as_str(), crate::names::name_of(&policy));
        }
    }

    fn state(value: f64, sigma: f64, target: f64) -> DrawnState {
        DrawnState {
            value,
            sigma,
            target,
            step: 0,
        }
    }

    /// A greedy certification plays the action `/predict` returns, bit for bit, so that its
    /// interval is the served action's; its episodes are its own (not the sampled ones) and
    /// the same on every run.
    #[test]
    fn the_greedy_policy_plays_the_predicted_action() {
        use crate::agent::inference::{PredictedAction, Predictor};
        for env in ["CartPole-v1", "Pendulum-v1"] {
            let checkpoint = untrained_checkpoint(env);
            let frozen = FrozenPolicy::from_checkpoint(&checkpoint).unwrap();
            let predictor = Predictor::from_checkpoint(&checkpoint).unwrap();
            let greedy = frozen
                .realized_returns(None, 8, 5, CertifiedPolicy::Greedy)
                .unwrap();
            let sampled = frozen
                .realized_returns(None, 8, 5, CertifiedPolicy::Sampled)
                .unwrap();
            assert_eq!(
                greedy,
                frozen
                    .realized_returns(None, 8, 5, CertifiedPolicy::Greedy)
                    .unwrap()
            );
            assert_ne!(greedy, sampled, "{env}");
            let mut rng = ChaCha8Rng::seed_from_u64(0);
            for (state, _) in &greedy {
                let head = frozen.actor.policy(state, 1);
                let played =
                    sample_action(&frozen.policy, &head, &frozen.actor.log_std, true, &mut rng)
                        .env_action;
                let asked: Vec<f64> = state.iter().map(|&x| f64::from(x)).collect();
                let predicted = predictor.predict(&[asked], None).unwrap().remove(0).action;
                let predicted: Vec<f32> = match predicted {
                    PredictedAction::Discrete(index) => vec![index as f32],
                    PredictedAction::Continuous(values) => {
                        values.iter().map(|&v| v as f32).collect()
                    }
                };
                assert_eq!(played, predicted, "{env} at {state:?}");
            }
        }
    }

    /// The checkpoint of a fresh, untrained run on `env`.
    fn untrained_checkpoint(env: &str) -> Checkpoint {
        let config = crate::agent::config::ConfigOverrides {
            env: Some(env.into()),
            ..Default::default()
        }
        .resolve()
        .unwrap();
        crate::agent::trainer::Trainer::new(config)
            .unwrap()
            .checkpoint()
            .unwrap()
    }

    /// The frozen, untrained policy of a fresh run on `env`.
    fn untrained(env: &str) -> FrozenPolicy {
        FrozenPolicy::from_checkpoint(&untrained_checkpoint(env)).unwrap()
    }

    /// Episodes 0.. of seed 3 played in `lanes` lanes, in episode order.
    fn draws_in(policy: &FrozenPolicy, episodes: usize, lanes: usize) -> Vec<Draw> {
        let mut batch = EnvBatch::new(&policy.env, &policy.env_options, lanes).unwrap();
        let k = horizon(policy.gamma).unwrap();
        let mut next = 0..episodes;
        let options = CertifyOptions {
            episodes,
            test_episodes: 0,
            seed: 3,
            policy: CertifiedPolicy::Sampled,
            groups: None,
            score: ScoreChoice::Sigma,
        };
        let (mut draws, _) = policy
            .play(
                &mut batch,
                k,
                &options,
                || next.next(),
                &StopSignal::default(),
                || {},
            )
            .unwrap();
        draws.sort_by_key(|(episode, _)| *episode);
        draws.into_iter().map(|(_, d)| d).collect()
    }

    fn draws(policy: &FrozenPolicy, episodes: usize) -> Vec<Draw> {
        draws_in(policy, episodes, LANES)
    }

    /// The procedure as the module states it, one episode at a time: the oracle of the lanes.
    fn sequential_draw(policy: &FrozenPolicy, episode: usize) -> Draw {
        let mut env = crate::env::make(&policy.env).unwrap();
        let mut rng = episode_rng(3, episode);
        let (limit, k) = (env.max_episode_steps(), horizon(policy.gamma).unwrap());
        let mut obs = env.reset(Some(rng.random())).unwrap();
        let (mut visited, mut rewards, mut terminated) = (Vec::new(), Vec::new(), false);
        let mut act = |obs: &[f32], rng: &mut ChaCha8Rng, rewards: &mut Vec<f64>| {
            let head = policy.actor.policy(obs, 1);
            let action = sample_action(&policy.policy, &head, &policy.actor.log_std, false, rng);
            let step = env
                .step(env_action(&policy.policy, &action.env_action))
                .unwrap();
            rewards.push(step.reward);
            (step.obs, step.terminated)
        };
        while !terminated && rewards.len() < limit {
            visited.extend_from_slice(&obs);
            (obs, terminated) = act(&obs, &mut rng, &mut rewards);
        }
        let t = rng.random_range(0..rewards.len());
        while !terminated && rewards.len() < t + k {
            (obs, terminated) = act(&obs, &mut rng, &mut rewards);
        }
        let end = rewards.len().min(t + k);
        let dim = obs.len();
        Draw {
            state: visited[t * dim..(t + 1) * dim].to_vec(),
            index: t,
            target: rewards[t..end]
                .iter()
                .rev()
                .fold(0.0, |g, r| r + policy.gamma * g),
            steps: rewards.len() as u64,
            max_abs_reward: rewards.iter().fold(0.0, |m, r| m.max(r.abs())),
        }
    }

    #[test]
    fn episodes_in_lock_step_are_the_episodes_played_one_at_a_time() {
        for env in ["CartPole-v1", "Pendulum-v1", "LunarLander-v3"] {
            let policy = untrained(env);
            let sequential: Vec<Draw> = (0..40).map(|i| sequential_draw(&policy, i)).collect();
            assert_eq!(draws_in(&policy, 40, 1), sequential, "{env}, one lane");
            assert_eq!(draws_in(&policy, 40, 16), sequential, "{env}, 16 lanes");
            assert_eq!(draws_in(&policy, 40, 7), sequential, "{env}, 7 lanes");
        }
    }

    #[test]
    fn the_return_to_go_is_the_discounted_sum_from_the_drawn_step_to_the_episode_end() {
        // CartPole pays 1 a step, so G = (1 - gamma^m) / (1 - gamma) with m the steps from
        // the drawn one to the end; an untrained policy's episodes terminate in the limit.
        let policy = untrained("CartPole-v1");
        for draw in draws(&policy, 200) {
            let m = draw.steps as usize - draw.index;
            let want = (1.0 - 0.99f64.powi(m as i32)) / (1.0 - 0.99);
            assert!(
                (draw.target - want).abs() < 1e-9,
                "{} vs {want}",
                draw.target
            );
            assert!(draw.index < draw.steps as usize && draw.steps < 500);
        }
    }

    #[test]
    fn a_time_limit_cut_episode_is_continued_past_the_limit_and_its_state_is_uniform() {
        // Pendulum never terminates: every episode runs its 200 steps, and then on until the
        // drawn step plus the horizon (88 steps at gamma 0.9).
        let policy = untrained("Pendulum-v1");
        let draws = draws(&policy, 2000);
        for draw in &draws {
            assert!(draw.index < 200);
            assert_eq!(draw.steps as usize, 200.max(draw.index + 88));
            assert!(
                draw.target < 0.0 && draw.target > -16.3 * 10.0,
                "{}",
                draw.target
            );
        }
        // Uniform on 0..200: mean 99.5, std 57.7; 4 standard errors of 2000 draws.
        let mean = draws.iter().map(|d| d.index as f64).sum::<f64>() / draws.len() as f64;
        assert!(
            (mean - 99.5).abs() < 4.0 * 57.7 / (2000f64).sqrt(),
            "{mean}"
        );
        let late = draws.iter().filter(|d| d.index >= 150).count() as f64 / 2000.0;
        assert!((late - 0.25).abs() < 0.04, "{late}");
    }

    #[test]
    fn a_certification_does_not_depend_on_the_threads_and_stops_on_cancel() {
        let policy = untrained("CartPole-v1");
        let options = CertifyOptions {
            episodes: 40,
            test_episodes: 20,
            seed: 11,
            policy: CertifiedPolicy::Sampled,
            groups: None,
            score: ScoreChoice::Sigma,
        };
        let run = |threads| {
            policy
                .certify(&options, threads, &StopSignal::default(), &|_| {})
                .unwrap()
                .unwrap()
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one.calibration, two.calibration);
        assert_eq!(one.test, two.test);
        // CartPole's rewards are all 1: the cut tail is gamma^H / (1 - gamma), H the first k
        // with gamma^k below the tolerance.
        assert_eq!(one.max_abs_reward, Some(1.0));
        let gamma = one.gamma;
        let tail = one.level(0.1).continuation_tail.unwrap();
        let k = horizon(gamma).unwrap();
        let tolerance = crate::agent::config::RETURN_TOLERANCE;
        assert!(gamma.powi(k as i32) < tolerance && gamma.powi(k as i32 - 1) >= tolerance);
        assert_eq!(tail, gamma.powi(k as i32) / (1.0 - gamma));
        let one_lane = policy
            .certify_in_lanes(&options, 2, 1, &StopSignal::default(), &|_| {})
            .unwrap()
            .unwrap();
        assert_eq!(one_lane.calibration, one.calibration);
        assert_eq!(one_lane.test, one.test);
        assert_eq!((one.calibration.len(), one.test.len()), (40, 20));
        assert!(one.uncertainty_head);
        let cancelled = policy
            .certify(&options, 1, &StopSignal::paused(), &|_| {})
            .unwrap();
        assert!(cancelled.is_none());
        let other_seed = policy
            .certify(
                &CertifyOptions {
                    seed: 12,
                    ..options
                },
                1,
                &StopSignal::default(),
                &|_| {},
            )
            .unwrap()
            .unwrap();
        assert_ne!(other_seed.calibration, one.calibration);
    }

    #[test]
    fn q_hat_is_the_kth_smallest_score_for_every_alpha() {
        // Scores 1..=9 (|G - V| / sigma with sigma 2): k = ceil((1 - alpha) * 10).
        let cert = Certification {
            options: CertifyOptions {
                episodes: 9,
                test_episodes: 0,
                seed: 0,
                policy: CertifiedPolicy::Sampled,
                groups: None,
                score: ScoreChoice::Sigma,
            },
            gamma: 0.99,
            uncertainty_head: true,
            calibration: (1..=9)
                .rev()
                .map(|i| state(0.0, 2.0, 2.0 * i as f64))
                .collect(),
            test: Vec::new(),
            test_observations: Vec::new(),
            env_steps: 0,
            seconds: 0.0,
            env_seconds: 0.0,
            max_abs_reward: None,
        };
        let q = cert.quantiles();
        assert_eq!(q.q_hat(0.1), Some(9.0));
        assert_eq!(q.q_hat(0.3), Some(7.0));
        assert_eq!(q.q_hat(0.5), Some(5.0));
        assert_eq!(q.q_hat(0.05), None, "k = 10 > n = 9");
        assert_eq!(cert.level(0.3).test_coverage, None);
        // Without a finite q-hat the interval is the whole line, which covers every state.
        let with_test = Certification {
            test: vec![state(0.0, 1.0, 1e9), state(0.0, 1.0, f64::NAN)],
            ..cert.clone()
        };
        assert_eq!(with_test.level(0.05).test_coverage, Some(1.0));
        assert_eq!(with_test.level(0.05).median_width, None);
        // The constant-width twin scores |G - V| itself.
        assert_eq!(cert.constant_width().quantiles().q_hat(0.3), Some(14.0));
    }

    #[test]
    fn a_diverged_network_s_states_stay_readable_and_never_conform() {
        let diverged = DrawnState {
            value: f64::NAN,
            sigma: f64::INFINITY,
            target: 3.0,
            step: 7,
        };
        let json = serde_json::to_string(&diverged).unwrap();
        assert_eq!(json, r#"{"value":null,"sigma":null,"target":3.0,"step":7}"#);
        let back: DrawnState = serde_json::from_str(&json).unwrap();
        assert!(back.value.is_nan() && back.sigma.is_nan() && back.target == 3.0);
        assert_eq!(back.score(), f64::INFINITY);
        assert_eq!(
            state(0.0, f64::NAN, 0.0).score(),
            f64::INFINITY,
            "NaN sigma"
        );
    }

    #[test]
    fn the_conditional_coverage_finds_the_bin_the_marginal_one_hides() {
        // 100 test states; those of the largest sigma miss (their G is far from V), the rest
        // are covered; calibration scores of 0.5 give q = 0.5.
        let state = |sigma: f64, miss: bool, step: usize| DrawnState {
            value: 0.0,
            sigma,
            target: if miss { 10.0 * sigma } else { 0.1 * sigma },
            step,
        };
        let certification = Certification {
            options: CertifyOptions {
                episodes: 50,
                test_episodes: 100,
                seed: 0,
                policy: CertifiedPolicy::Sampled,
                groups: None,
                score: ScoreChoice::Sigma,
            },
            gamma: 0.99,
            uncertainty_head: true,
            calibration: (0..50)
                .map(|i| state(1.0, false, i))
                .map(|s| DrawnState { target: 0.5, ..s })
                .collect(),
            test: (0..100)
                .map(|i| state(1.0 + i as f64, i >= 90, (i * 37) % 100))
                .collect(),
            test_observations: Vec::new(),
            env_steps: 0,
            seconds: 0.0,
            env_seconds: 0.0,
            max_abs_reward: None,
        };
        let c = certification.conditional(0.1).unwrap();
        assert_eq!(c.by_sigma.len(), 10);
        assert!(c.by_sigma.iter().all(|b| b.n == 10));
        assert_eq!(
            c.by_sigma[..9]
                .iter()
                .map(|b| b.coverage)
                .collect::<Vec<_>>(),
            [1.0; 9]
        );
        assert_eq!(c.by_sigma[9].coverage, 0.0);
        assert_eq!(
            (c.worst_by.as_str(), c.worst.low, c.worst.high),
            ("sigma", 91.0, 100.0)
        );
        // The misses spread over the steps: no step bin is as bad.
        assert!(
            c.by_step.iter().all(|b| b.coverage >= 0.5),
            "{:?}",
            c.by_step
        );
        let total: usize = c.by_step.iter().map(|b| b.n).sum();
        assert_eq!(total, 100);
    }

    /// Misses confined to the top fifth of one feature: that feature's bin is the worst and
    /// the only one the Holm-adjusted test flags; a two-valued feature gets a bin per value
    /// and the tied sigma a single bin.
    #[test]
    fn the_conditional_coverage_finds_the_feature_slab_that_misses() {
        let n = 200;
        let miss = |i: usize| i >= 170;
        let certification = Certification {
            options: CertifyOptions {
                episodes: 50,
                test_episodes: n,
                seed: 0,
                policy: CertifiedPolicy::Sampled,
                groups: None,
                score: ScoreChoice::Sigma,
            },
            gamma: 0.99,
            uncertainty_head: false,
            calibration: (0..50).map(|_| state(0.0, 1.0, 0.5)).collect(),
            test: (0..n)
                .map(|i| DrawnState {
                    step: i % 7,
                    ..state(0.0, 1.0, if miss(i) { 10.0 } else { 0.1 })
                })
                .collect(),
            test_observations: (0..n)
                .map(|i| vec![((i * 37) % n) as f32, i as f32, (i % 2) as f32])
                .collect(),
            env_steps: 0,
            seconds: 0.0,
            env_seconds: 0.0,
            max_abs_reward: None,
        };
        let c = certification.conditional(0.1).unwrap();
        assert_eq!(c.by_sigma.len(), 1, "one sigma value, one bin");
        assert_eq!(c.by_sigma[0].n, n);
        assert_eq!(c.by_step.len(), 7, "a bin per step value");
        assert_eq!(c.by_feature.len(), 3);
        let two_valued: Vec<(f64, f64, usize)> = c.by_feature[2]
            .bins
            .iter()
            .map(|b| (b.low, b.high, b.n))
            .collect();
        assert_eq!(two_valued, [(0.0, 0.0, 100), (1.0, 1.0, 100)]);
        let slab = &c.by_feature[1].bins;
        assert_eq!(
            slab.iter().map(|b| (b.n, b.coverage)).collect::<Vec<_>>(),
            [(40, 1.0), (40, 1.0), (40, 1.0), (40, 1.0), (40, 0.25)]
        );
        assert_eq!(
            (c.worst_by.as_str(), c.worst_feature, c.worst.coverage),
            ("feature", Some(1), 0.25)
        );
        assert!(slab[4].p_below_target_holm.unwrap() < 1e-6, "{:?}", slab[4]);
        assert_eq!(c.undercovered_bins, 1, "{c:?}");
        // The same misses spread over feature 0 are not flagged, though its bins sit below 0.9.
        assert!(c.by_feature[0].bins.iter().any(|b| b.coverage < 0.9));
        assert!(
            c.by_feature[0]
                .bins
                .iter()
                .all(|b| b.p_below_target_holm.unwrap() > 0.05)
        );
    }

    #[test]
    fn equal_count_bins_never_split_equal_values() {
        let keys = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 3.0];
        let bins = equal_count_bins(&keys, 5, |&k| k);
        // The cuts at 2 and 4 move past the six zeros; the next ones fall where they would.
        assert_eq!(bins, [&keys[..6], &keys[6..8], &keys[8..]]);
        let distinct: Vec<f64> = (0..10).map(f64::from).collect();
        let bins = equal_count_bins(&distinct, 5, |&k| k);
        assert!(bins.iter().all(|b| b.len() == 2), "{bins:?}");
        assert!(equal_count_bins(&[] as &[f64], 5, |&k| k).is_empty());
    }

    #[test]
    fn the_coverage_given_a_calibration_is_the_beta_quantile() {
        // n = 9, alpha = 0.1: k = 9, Beta(9, 1) has cdf x^9, so its 5% quantile is 0.05^(1/9).
        let c = coverage_given_calibration(9, 0.1, 0.05).unwrap();
        assert!((c - 0.05f64.powf(1.0 / 9.0)).abs() < 1e-9, "{c}");
        // More calibration episodes: the bound closes in on 1 - alpha from below.
        let bounds: Vec<f64> = [100, 1000, 10_000]
            .iter()
            .map(|&n| coverage_given_calibration(n, 0.1, 0.05).unwrap())
            .collect();
        assert!(
            bounds.windows(2).all(|w| w[0] < w[1]) && bounds[2] < 0.9,
            "{bounds:?}"
        );
        assert!(bounds[2] > 0.895, "{bounds:?}");
        // Too few episodes for the level: no finite interval, no bound.
        assert_eq!(coverage_given_calibration(5, 0.1, 0.05), None);
    }

    #[test]
    fn clopper_pearson_matches_known_values() {
        // Reference values from scipy.stats.binomtest(k, n).proportion_ci(method="exact").
        for (k, n, low, high) in [
            (90, 100, 0.823_777_402_259_824_7, 0.950_995_310_778_514_1),
            (451, 500, 0.872_511_457_314_109_4, 0.926_617_414_392_259_8),
        ] {
            let (lo, hi) = clopper_pearson(k, n, 0.05).unwrap();
            assert!(
                (lo - low).abs() < 1e-9 && (hi - high).abs() < 1e-9,
                "{k}/{n}: {lo} {hi}"
            );
        }
        assert_eq!(clopper_pearson(0, 10, 0.05).unwrap().0, 0.0);
        assert_eq!(clopper_pearson(10, 10, 0.05).unwrap().1, 1.0);
        assert_eq!(clopper_pearson(1, 0, 0.05), None);
    }

    /// Split conformal on exchangeable draws covers with probability in
    /// [1 - alpha, 1 - alpha + 1/(n + 1)]: checked over many synthetic calibrations of a
    /// heteroscedastic target, with sigma shaping the interval.
    #[test]
    fn coverage_over_many_exchangeable_draws_is_within_the_split_conformal_bounds() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (n, test_n, trials) = (99, 200, 2000);
        let draw = |rng: &mut ChaCha8Rng| {
            let x: f64 = rng.random_range(0.0..1.0);
            let sigma = 0.1 + x;
            let noise: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng);
            state(x, sigma, x + sigma * noise)
        };
        for alpha in [0.05, 0.1, 0.2] {
            let mut covered = 0usize;
            for _ in 0..trials {
                let cert = Certification {
                    options: CertifyOptions {
                        episodes: n,
                        test_episodes: test_n,
                        seed: 0,
                        policy: CertifiedPolicy::Sampled,
                        groups: None,
                        score: ScoreChoice::Sigma,
                    },
                    gamma: 0.99,
                    uncertainty_head: true,
                    calibration: (0..n).map(|_| draw(&mut rng)).collect(),
                    test: (0..test_n).map(|_| draw(&mut rng)).collect(),
                    test_observations: Vec::new(),
                    env_steps: 0,
                    seconds: 0.0,
                    env_seconds: 0.0,
                    max_abs_reward: None,
                };
                let level = cert.level(alpha);
                covered += (level.test_coverage.unwrap() * test_n as f64).round() as usize;
            }
            let coverage = covered as f64 / (trials * test_n) as f64;
            // Sampling error of the mean coverage over the trials: the calibration's Beta
            // spread (~0.03 at n = 99) dominates, divided by sqrt(trials).
            let se = (alpha * (1.0 - alpha) / (n as f64 + 2.0)).sqrt() / (trials as f64).sqrt();
            let (low, high) = (1.0 - alpha, 1.0 - alpha + 1.0 / (n as f64 + 1.0));
            assert!(
                coverage >= low - 4.0 * se && coverage <= high + 4.0 * se,
                "alpha {alpha}: coverage {coverage} outside [{low}, {high}] +- 4 x {se}"
            );
        }
    }
}
