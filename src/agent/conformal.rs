//! Conformal calibration of the critic (paper section 4.3, eq. 4-5, Algorithm 1 lines 5-11).
//!
//! Plain f32/f64 arithmetic, no burn: the trainer hands over `(V(s), G, sigma(s))` tuples from each
//! rollout and reads back q-hat, the intervals and the three coverage numbers of docs/ARCHITECTURE.md
//! ("Coverage, defined"): `coverage_online` (out of sample, measured here before the tuples enter the
//! window), `coverage_window` (in sample) and `coverage_eval` (Monte-Carlo returns, [`CoverageMeter`]).
//!
//! Tie rule, used everywhere in this file: a tuple is covered when `|V - G| <= q * max(sigma, 1e-6)`,
//! i.e. when its score (eq. 4) is `<= q`. That is the rule under which the k-th smallest score is a
//! valid split-conformal quantile, so a window's own coverage is `>= 1 - alpha` by construction.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

/// eq. 4's epsilon: the floor on sigma(s), so a near-zero uncertainty cannot blow a score up to infinity.
const SIGMA_FLOOR: f64 = 1e-6;

/// Relative slack taken off `(1 - alpha)(n + 1)` before the ceiling: products such as
/// `(1 - 0.7) * 10 = 3.0000000000000004` must give k = 3, not 4. Far above f64 rounding error,
/// far below any real distance from an integer that a user-chosen alpha produces.
const RANK_SLACK: f64 = 1e-12;

/// Quantile tracking's q stays within this range.
const TRACKED_Q_RANGE: (f64, f64) = (1e-30, 1e30);
/// The tracked window's ln c stays within +- this (a factor of 1000 either way).
const LOG_FACTOR_BOUND: f64 = 6.907_755_278_982_137;

/// One calibration tuple from a rollout: the value prediction V(s) made at rollout time,
/// the lambda-return target G, the uncertainty sigma(s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationTuple {
    /// V(s) as predicted when the rollout was collected.
    pub value: f32,
    /// The lambda-return G = A^GAE + V_old(s), PPO's value target.
    pub target: f32,
    /// The uncertainty head's sigma(s) (softplus output, so > 0 unless it underflows).
    pub sigma: f32,
}

/// eq. 4: `|V - G| / max(sigma, 1e-6)`.
///
/// A NaN (a diverged network) scores `f64::INFINITY`: it is never covered by a finite q and it
/// sorts as the least conforming tuple, so q-hat is never NaN.
pub fn conformity_score(t: &CalibrationTuple) -> f64 {
    score(t.value.into(), t.target.into(), t.sigma.into())
}

/// eq. 4 on plain numbers, for a training tuple and a certified state alike. A NaN sigma is
/// checked on its own, since `f64::max` would floor it to 1e-6.
pub fn score(value: f64, target: f64, sigma: f64) -> f64 {
    let score = (value - target).abs() / floored_sigma(sigma);
    if score.is_nan() || sigma.is_nan() {
        f64::INFINITY
    } else {
        score
    }
}

/// Split-conformal finite-sample quantile (paper sections 3.2 and 4.3): the k-th smallest score with
/// `k = ceil((1 - alpha)(n + 1))`, which is the `(1 - alpha)(n + 1)/n` empirical quantile of eq. 5.
///
/// Returns `f64::INFINITY` when `k > n` (including `n == 0` and `alpha <= 0`): too few scores to
/// certify the level, so only the whole line is valid. Returns `0.0` when `alpha >= 1` (no coverage
/// is asked for; scores are non-negative). A NaN alpha is treated conservatively as infinite q.
/// The caller's slice is left untouched (the selection runs on a copy), so a FIFO stays in order.
pub fn conformal_quantile(scores: &[f64], alpha: f64) -> f64 {
    quantile_in_place(&mut scores.to_vec(), alpha)
}

/// [`conformal_quantile`] on a scratch buffer the caller owns and lets us reorder.
fn quantile_in_place(scores: &mut [f64], alpha: f64) -> f64 {
    if alpha >= 1.0 {
        return 0.0;
    }
    let k = conformal_rank(scores.len(), alpha);
    if k == 0 || k > scores.len() {
        return f64::INFINITY;
    }
    // O(n) selection instead of a sort: only the k-th order statistic is needed.
    let (_, kth, _) = scores.select_nth_unstable_by(k - 1, f64::total_cmp);
    *kth
}

/// `k = ceil((1 - alpha)(n + 1))`, guarded against products that land a hair above an integer.
/// 0 for a NaN alpha (the `as` cast saturates NaN to 0).
pub(super) fn conformal_rank(n: usize, alpha: f64) -> usize {
    let x = (1.0 - alpha) * (n as f64 + 1.0);
    (x * (1.0 - RANK_SLACK)).ceil() as usize
}

pub(super) fn floored_sigma(sigma: f64) -> f64 {
    sigma.max(SIGMA_FLOOR)
}

/// eq. 5: `(V - q * sigma, V + q * sigma)`, with sigma floored at eq. 4's 1e-6 so the interval is
/// exactly the set of targets whose score is `<= q` (and `inf * 0` cannot produce NaN bounds).
pub fn interval(value: f64, sigma: f64, q: f64) -> (f64, f64) {
    let half = q * floored_sigma(sigma);
    (value - half, value + half)
}

/// The tie rule of this module: covered iff score <= q.
fn is_covered(t: &CalibrationTuple, q: f64) -> bool {
    conformity_score(t) <= q
}

/// How q-hat follows the stream. Each method's guarantee is in its variant's doc.
///
/// The guarantees of the per-tuple methods (Aci, QuantileTracking) are for the sequential
/// protocol, where a tuple's target is revealed before the next tuple is scored. A lambda-return
/// is known only at its rollout's end, and it shares rewards with its neighbours', so stepping
/// through a rollout in time order lets q_t lean on targets that overlap tuple t's own: their
/// per-tuple coverage meets 1 - alpha by construction, not as a forecast. What a deployment sees
/// is [`OnlineRecord::coverage_delayed`], every tuple against the q in force when its rollout
/// began; for the window, which moves only between rollouts, the two are the same.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationMode {
    /// The paper's split-conformal window: q-hat at the fixed level alpha over the calibration
    /// set, recomputed every N_update finished episodes (Algorithm 1 lines 9-10). Exchangeable
    /// data would give coverage >= 1 - alpha; a drifting stream has no guarantee.
    Window,
    /// Adaptive conformal inference as published (Gibbs & Candes 2021): one step per tuple in
    /// time order, `alpha_{t+1} = alpha_t + eta (alpha - err_t)`, with `q_t` the set's conformal
    /// quantile at level `alpha_t` (infinite while `alpha_t < 1/(n + 1)`, zero once
    /// `alpha_t >= 1`). The set is sorted once per rollout, so a lookup is one index. Guarantee,
    /// for any stream: `|mean err - alpha| <= (max(alpha, 1 - alpha) + eta) / (eta T)` over T tuples.
    Aci {
        /// Step size of the level update, per tuple.
        eta: f64,
    },
    /// Quantile tracking, the P term of conformal PID control (Angelopoulos, Candes & Tibshirani
    /// 2023), on the log-score: `ln q_{t+1} = ln q_t + lr (err_t - alpha)`, one step per tuple,
    /// from the set's conformal quantile once it holds `n_min` tuples. Tracking the log makes
    /// the step free of the scores' units and lets q follow a jump of the scores by a factor f
    /// within about `ln f / lr` misses. q is kept within [1e-30, 1e30], so it is never infinite
    /// nor zero. Guarantee, for any stream whose log-scores lie in a range of width R (a score
    /// of exactly 0 or beyond 1e30 leaves the clamp to absorb the difference):
    /// `|mean err - alpha| <= (R + lr) / (lr T)` over T tuples.
    QuantileTracking {
        /// Step of ln q per unit of miscoverage, per tuple.
        lr: f64,
    },
    /// ACI fed the deployable error: q is the set's conformal quantile at `alpha_r`, fixed for a
    /// whole rollout, and the level steps once after it on that rollout's miscoverage,
    /// `alpha_{r+1} = alpha_r + eta (alpha - err_r)`. Gibbs & Candes' argument holds with rollouts
    /// for tuples (the level stays within [-eta, 1 + eta]: an infinite q misses nothing, an
    /// empty set everything), so over R rollouts, on any stream:
    /// `|mean err_r - alpha| <= (max(alpha, 1 - alpha) + eta) / (eta R)`.
    AciPerRollout {
        /// Step size of the level update, per rollout.
        eta: f64,
    },
    /// Quantile tracking fed the deployable error: q is fixed for a whole rollout and steps
    /// once after it, `ln q_{r+1} = ln q_r + lr (err_r - alpha)`, from the set's conformal
    /// quantile. Over R rollouts, on a stream whose log-scores lie in a range of width W, and
    /// while the clamp [1e-30, 1e30] never binds (`OnlineRecord::clamp_binds` = 0):
    /// `|mean err_r - alpha| <= (W + lr) / (lr R)`.
    QuantileTrackingPerRollout {
        /// Step of ln q per unit of a rollout's miscoverage.
        lr: f64,
    },
    /// The window corrected between rollouts, for the deployable protocol: q is the set's
    /// conformal quantile at alpha, recomputed after every rollout, times a factor tracked once
    /// per rollout on that rollout's miscoverage, `ln c_{r+1} = ln c_r + eta (err_r - alpha)`.
    /// q moves only between rollouts, so every tuple meets the q in force when its rollout
    /// began. The set's quantile follows the scale of the scores (the scorecaster of conformal
    /// PID), the factor corrects the bias that the window's exchangeability assumption leaves.
    /// Guarantee, exactly: while the clamp of ln c to [-ln 1000, ln 1000] never binds
    /// (`OnlineRecord::clamp_binds` = 0, which the runs log), the steps telescope,
    /// `ln c_{R+1} = eta sum_r (err_r - alpha)`, so the mean over R rollouts of err_r is within
    /// ln 1000 / (eta R) of alpha (the mean over tuples too, a trainer's rollouts being all of
    /// one size). A bind breaks the telescoping, and with it the bound.
    TrackedWindow {
        /// Step of ln c per unit of a rollout's miscoverage.
        eta: f64,
    },
}

/// Which tuples of the stream form the calibration set.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema, Hash,
)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationSet {
    /// The paper's FIFO (Algorithm 1 line 8): the newest N_cal tuples. A rollout longer than
    /// N_cal leaves only its tail, whose lambda-returns the rollout's end cuts short.
    #[default]
    Fifo,
    /// min(N_cal, rollout length) tuples spread evenly over each rollout enter the FIFO, so the
    /// set holds the states and returns of whole rollouts rather than of their tail.
    Spread,
}

impl CalibrationSet {
    pub const ALL: [CalibrationSet; 2] = [CalibrationSet::Fifo, CalibrationSet::Spread];
}

/// Calibration hyperparameters (Algorithm 1's "Require" line; defaults from paper Table 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibratorConfig {
    /// Target miscoverage rate alpha.
    pub alpha: f64,
    /// Calibration set capacity N_cal (FIFO, newest tuples kept).
    pub n_cal: usize,
    /// Minimum set size N_min before the set is ever read.
    pub n_min: usize,
    /// Window mode: recompute q-hat every N_update finished episodes.
    pub n_update: usize,
    pub mode: CalibrationMode,
    #[serde(default)]
    pub set: CalibrationSet,
    /// `false` is the "no conformal" ablation (paper Table 4): q-hat stays fixed at 1.0, coverage is
    /// still measured.
    pub conformal: bool,
}

impl Default for CalibratorConfig {
    fn default() -> Self {
        Self {
            alpha: 0.1,
            n_cal: 500,
            n_min: 100,
            n_update: 15,
            mode: CalibrationMode::Window,
            set: CalibrationSet::Fifo,
            conformal: true,
        }
    }
}

/// What observing one rollout reports, each tuple scored with the q it met (before it entered the
/// set).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RolloutCalibration {
    /// Fraction of this rollout's tuples covered. NaN for an empty rollout.
    pub coverage_online: f64,
    /// Mean interval width `2 q max(sigma, 1e-6)` (eq. 6); `f64::INFINITY` when any interval was
    /// infinite, NaN for an empty rollout.
    pub mean_width: f64,
    /// Median interval width (infinite when more than half the intervals were).
    pub median_width: f64,
    /// Fraction of this rollout's intervals that were infinite.
    pub infinite_share: f64,
    /// Whether the q this rollout met was calibrated on data. The rollouts before (burn-in,
    /// scored with the initial q = 1) are left out of the run's online record.
    pub calibrated: bool,
    /// Whether q-hat was recomputed from the set at the end of this rollout (Window, the ACIs,
    /// TrackedWindow), or the set refreshed (the quantile trackings, whose q moves by itself).
    pub q_updated: bool,
}

/// The online record of a run over its calibrated rollouts (burn-in left out): what the summary,
/// the API and the experiments report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct OnlineRecord {
    /// Coverage over all their tuples, each scored in time order against the q its predecessors
    /// left (the online protocol of Gibbs & Candes: a label is revealed before the next tuple).
    pub coverage: Option<f64>,
    /// The same tuples against the q in force when their rollout began: the coverage a live
    /// deployment would see, since a lambda-return is known only at the rollout's end. Equal to
    /// `coverage` for the window, which moves only between rollouts.
    #[serde(default)]
    pub coverage_delayed: Option<f64>,
    /// Median and quartiles of the per-rollout coverage (linear interpolation).
    pub coverage_median: Option<f64>,
    pub coverage_q25: Option<f64>,
    pub coverage_q75: Option<f64>,
    /// Share of their intervals that were infinite.
    pub infinite_share: Option<f64>,
    /// Median over rollouts of each rollout's median width; None when it is infinite.
    pub width_median: Option<f64>,
    /// Rollouts counted.
    pub rollouts: u64,
    /// Steps at which a clamp bound: of the tracked window's factor, or of quantile tracking's
    /// q. The methods' long-run bounds hold only while it is 0.
    #[serde(default)]
    pub clamp_binds: u64,
}

/// Counts targets that fall inside their intervals. Serves `coverage_eval` (Monte-Carlo returns on
/// evaluation episodes) and, inside [`Calibrator`], the cumulative `coverage_online`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CoverageMeter {
    covered: u64,
    total: u64,
}

impl CoverageMeter {
    /// An empty meter.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records one target against its interval; the interval is closed, matching the module's
    /// tie rule (score <= q).
    pub fn add(&mut self, lower: f64, upper: f64, target: f64) {
        self.record(lower <= target && target <= upper);
    }

    /// Fraction covered, `None` before anything was recorded.
    pub fn fraction(&self) -> Option<f64> {
        (self.total > 0).then(|| self.covered as f64 / self.total as f64)
    }

    fn record(&mut self, covered: bool) {
        self.record_many(u64::from(covered), 1);
    }

    fn record_many(&mut self, covered: u64, total: u64) {
        self.covered += covered;
        self.total += total;
    }
}

/// The calibration set and q-hat of Algorithm 1, with its coverage bookkeeping. Serializable as a
/// whole so a resumed run continues with the same set, q-hat, episode counter and ACI level.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Calibrator {
    cfg: CalibratorConfig,
    /// D_cal: newest tuples at the back, at most `n_cal` of them (Algorithm 1 line 8).
    window: VecDeque<CalibrationTuple>,
    /// JSON has no infinity; an infinite q-hat (k > n) is stored as `null`.
    #[serde(with = "infinite_as_null")]
    q_hat: f64,
    /// Finished episodes since q-hat was last recomputed.
    episodes_since_update: usize,
    /// q-hat has been calibrated on data (or is fixed by the no-conformal ablation); rollouts
    /// scored before are burn-in. None in a checkpoint written before it existed: see
    /// [`Calibrator::is_calibrated`].
    #[serde(default)]
    calibrated: Option<bool>,
    /// Out-of-sample coverage over the calibrated rollouts.
    online: CoverageMeter,
    /// The same tuples against the q in force when their rollout began: what a deployment sees,
    /// where a tuple's lambda-return is known only at the rollout's end.
    #[serde(default)]
    delayed: CoverageMeter,
    /// Of the same tuples, those whose interval was infinite (counted as "covered").
    #[serde(default)]
    infinite: CoverageMeter,
    /// Per calibrated rollout: its coverage and its median width (None: infinite).
    #[serde(default)]
    rollout_coverage: Vec<f64>,
    #[serde(default)]
    rollout_width: Vec<Option<f64>>,
    /// ACI's current level; stays at `alpha` in the other modes.
    alpha_t: f64,
    /// The tracked window's ln c; 0 in the other modes.
    #[serde(default)]
    log_factor: f64,
    /// Steps whose clamp bound: see [`OnlineRecord::clamp_binds`].
    #[serde(default)]
    clamp_binds: u64,
}

impl Calibrator {
    /// Empty set, q-hat = 1.0 (Algorithm 1 line 1).
    pub fn new(cfg: CalibratorConfig) -> Self {
        Self {
            window: VecDeque::with_capacity(cfg.n_cal),
            q_hat: 1.0,
            episodes_since_update: 0,
            calibrated: Some(!cfg.conformal),
            online: CoverageMeter::new(),
            delayed: CoverageMeter::new(),
            infinite: CoverageMeter::new(),
            rollout_coverage: Vec::new(),
            rollout_width: Vec::new(),
            alpha_t: cfg.alpha,
            log_factor: 0.0,
            clamp_binds: 0,
            cfg,
        }
    }

    pub fn config(&self) -> &CalibratorConfig {
        &self.cfg
    }

    /// Whether q-hat was calibrated on data. A checkpoint from before the flag existed has the
    /// ablation's fixed q, or a set that reached N_min and (the window, which also waits for
    /// N_update episodes) a q-hat moved from its initial 1, or is still in its burn-in.
    fn is_calibrated(&self) -> bool {
        self.calibrated.unwrap_or_else(|| {
            let computed = self.window.len() >= self.cfg.n_min
                && (self.cfg.mode != CalibrationMode::Window || self.q_hat != 1.0);
            !self.cfg.conformal || computed
        })
    }

    /// Algorithm 1 lines 5-11 for one PPO rollout (`tuples` in time order, oldest first):
    /// 1. each tuple is scored against the q in force for it: q-hat (Window, TrackedWindow and
    ///    the per-rollout methods), the set's quantile at `alpha_t` (Aci) or the tracked q
    ///    (QuantileTracking), the last two stepping after every tuple once the set holds `n_min`
    ///    tuples; TrackedWindow steps its factor, AciPerRollout its level and
    ///    QuantileTrackingPerRollout its q once, on the rollout's miscoverage;
    /// 2. the tuples enter the set (line 8): the newest `n_cal`, or an even spread (Spread);
    /// 3. Window: `finished_episodes` add to the episode counter; once it reaches `n_update` and
    ///    the set holds `n_min` tuples (line 9), q-hat is recomputed at level alpha (line 10) and
    ///    the counter reset. Episodes finished while the set is short keep counting, so the first
    ///    update comes as soon as the set is full enough. The other modes refresh after every
    ///    rollout: the ACIs their q-hat at `alpha_t`, TrackedWindow its q-hat as quantile times
    ///    factor.
    ///
    /// With `conformal == false` q-hat stays 1.0 and `alpha_t` stays `alpha`; coverage is measured.
    pub fn observe_rollout(
        &mut self,
        tuples: &[CalibrationTuple],
        finished_episodes: usize,
    ) -> RolloutCalibration {
        let counted = self.is_calibrated();
        let stepping = counted && self.cfg.conformal;
        let sorted = match self.cfg.mode {
            CalibrationMode::Aci { .. } if stepping => self.sorted_scores(),
            _ => Vec::new(),
        };
        let q_start = match self.cfg.mode {
            CalibrationMode::Aci { .. } if stepping => sorted_quantile(&sorted, self.alpha_t),
            _ => self.q_hat,
        };
        // ACI's empty set at the rollout's start, as for every tuple below.
        let levelled = matches!(
            self.cfg.mode,
            CalibrationMode::Aci { .. } | CalibrationMode::AciPerRollout { .. }
        ) && stepping;
        let empty_at_start = levelled && self.alpha_t >= 1.0;
        let mut covered = 0u64;
        let mut covered_at_start = 0u64;
        let mut infinite = 0u64;
        let mut widths = Vec::with_capacity(tuples.len());
        for t in tuples {
            let q = match self.cfg.mode {
                CalibrationMode::Aci { .. } if stepping => sorted_quantile(&sorted, self.alpha_t),
                _ => self.q_hat,
            };
            // A level alpha_t >= 1 asks for the empty set: a miss even for a score of 0, or
            // alpha_t would keep rising past Gibbs & Candes' range [-eta, 1 + eta].
            let empty = levelled && self.alpha_t >= 1.0;
            let hit = !empty && is_covered(t, q);
            let err = if hit { 0.0 } else { 1.0 };
            match self.cfg.mode {
                CalibrationMode::Aci { eta } if stepping => {
                    self.alpha_t += eta * (self.cfg.alpha - err);
                }
                CalibrationMode::QuantileTracking { lr } if stepping => {
                    self.step_tracked_q(lr * (err - self.cfg.alpha));
                }
                _ => {}
            }
            covered += u64::from(hit);
            covered_at_start += u64::from(!empty_at_start && is_covered(t, q_start));
            infinite += u64::from(q.is_infinite());
            widths.push(2.0 * q * floored_sigma(t.sigma.into()));
        }
        let n = tuples.len() as f64;
        let mean_width = widths.iter().sum::<f64>() / n;
        widths.sort_by(f64::total_cmp);
        let median_width = percentile(&widths, 0.5).unwrap_or(f64::NAN);
        let coverage_online = covered as f64 / n;
        let miss_gap = 1.0 - coverage_online - self.cfg.alpha;
        if stepping && !tuples.is_empty() {
            match self.cfg.mode {
                // Not while the set's quantile is infinite (a short set at a small alpha): every
                // tuple is covered then, and the factor would fall to its clamp before q is
                // first finite.
                CalibrationMode::TrackedWindow { eta } if self.q_hat.is_finite() => {
                    let raw = self.log_factor + eta * miss_gap;
                    self.log_factor = raw.clamp(-LOG_FACTOR_BOUND, LOG_FACTOR_BOUND);
                    self.clamp_binds += u64::from(self.log_factor != raw);
                }
                CalibrationMode::AciPerRollout { eta } => self.alpha_t -= eta * miss_gap,
                CalibrationMode::QuantileTrackingPerRollout { lr } => {
                    self.step_tracked_q(lr * miss_gap);
                }
                _ => {}
            }
        }
        if counted && !tuples.is_empty() {
            self.online.record_many(covered, tuples.len() as u64);
            self.delayed
                .record_many(covered_at_start, tuples.len() as u64);
            self.infinite.record_many(infinite, tuples.len() as u64);
            self.rollout_coverage.push(coverage_online);
            self.rollout_width
                .push(median_width.is_finite().then_some(median_width));
        }

        self.enter(tuples);

        self.episodes_since_update += finished_episodes;
        let q_updated = self.cfg.conformal
            && self.window.len() >= self.cfg.n_min
            && (self.episodes_since_update >= self.cfg.n_update
                || self.cfg.mode != CalibrationMode::Window);
        if q_updated {
            let mut scores = self.window_scores();
            match self.cfg.mode {
                CalibrationMode::Window => {
                    self.q_hat = quantile_in_place(&mut scores, self.cfg.alpha);
                    self.episodes_since_update = 0;
                }
                CalibrationMode::Aci { .. } | CalibrationMode::AciPerRollout { .. } => {
                    self.q_hat = quantile_in_place(&mut scores, self.alpha_t);
                }
                CalibrationMode::QuantileTracking { .. }
                | CalibrationMode::QuantileTrackingPerRollout { .. }
                    if !counted =>
                {
                    // Start from the set's own quantile instead of the arbitrary 1.
                    self.q_hat = tracking_start(&mut scores, self.cfg.alpha);
                }
                CalibrationMode::QuantileTracking { .. }
                | CalibrationMode::QuantileTrackingPerRollout { .. } => {}
                CalibrationMode::TrackedWindow { .. } => {
                    self.q_hat =
                        quantile_in_place(&mut scores, self.cfg.alpha) * self.log_factor.exp();
                }
            }
            self.calibrated = Some(true);
        }

        RolloutCalibration {
            coverage_online,
            mean_width,
            median_width,
            infinite_share: infinite as f64 / n,
            calibrated: counted,
            q_updated,
        }
    }

    /// Line 8: the rollout's tuples enter the FIFO, all of its newest `n_cal` or an even spread.
    fn enter(&mut self, tuples: &[CalibrationTuple]) {
        let keep = tuples.len().min(self.cfg.n_cal);
        let mut push = |t: CalibrationTuple| {
            if self.window.len() == self.cfg.n_cal {
                self.window.pop_front();
            }
            self.window.push_back(t);
        };
        match self.cfg.set {
            CalibrationSet::Fifo => tuples[tuples.len() - keep..].iter().for_each(|t| push(*t)),
            // The midpoints of `keep` equal strides: deterministic, in time order.
            CalibrationSet::Spread => (0..keep)
                .map(|j| (2 * j + 1) * tuples.len() / (2 * keep))
                .for_each(|i| push(tuples[i])),
        }
    }

    /// The conformal quantile q-hat in force.
    pub fn q_hat(&self) -> f64 {
        self.q_hat
    }

    /// eq. 5 at the q-hat in force: see [`interval`].
    pub fn interval(&self, value: f64, sigma: f64) -> (f64, f64) {
        interval(value, sigma, self.q_hat)
    }

    /// In-sample coverage: the fraction of the set's own scores `<= q-hat`; `None` while empty.
    pub fn coverage_window(&self) -> Option<f64> {
        if self.window.is_empty() {
            return None;
        }
        let covered = self
            .window
            .iter()
            .filter(|t| is_covered(t, self.q_hat))
            .count();
        Some(covered as f64 / self.window.len() as f64)
    }

    /// Cumulative out-of-sample coverage over the calibrated rollouts; `None` before any.
    pub fn coverage_online_cumulative(&self) -> Option<f64> {
        self.online.fraction()
    }

    /// The run's online record so far.
    pub fn online_record(&self) -> OnlineRecord {
        let mut coverage = self.rollout_coverage.clone();
        coverage.sort_by(f64::total_cmp);
        let mut widths: Vec<f64> = self
            .rollout_width
            .iter()
            .map(|w| w.unwrap_or(f64::INFINITY))
            .collect();
        widths.sort_by(f64::total_cmp);
        OnlineRecord {
            coverage: self.online.fraction(),
            coverage_delayed: self.delayed.fraction(),
            coverage_median: percentile(&coverage, 0.5),
            coverage_q25: percentile(&coverage, 0.25),
            coverage_q75: percentile(&coverage, 0.75),
            infinite_share: self.infinite.fraction(),
            width_median: percentile(&widths, 0.5).filter(|w| w.is_finite()),
            rollouts: coverage.len() as u64,
            clamp_binds: self.clamp_binds,
        }
    }

    /// Tuples currently in the set (at most `n_cal`).
    pub fn window_len(&self) -> usize {
        self.window.len()
    }

    /// ACI's level after the latest tuple, or `alpha` in the other modes.
    pub fn alpha_t(&self) -> f64 {
        self.alpha_t
    }

    /// Quantile tracking's step `ln q += step`, clamped, so a diverged stream (every score
    /// infinite) cannot drive q to infinity or to 0, from where no number of steps brings it
    /// back; a step the clamp cut is counted.
    fn step_tracked_q(&mut self, step: f64) {
        let raw = self.q_hat * step.exp();
        self.q_hat = raw.clamp(TRACKED_Q_RANGE.0, TRACKED_Q_RANGE.1);
        self.clamp_binds += u64::from(self.q_hat != raw);
    }

    fn window_scores(&self) -> Vec<f64> {
        self.window.iter().map(conformity_score).collect()
    }

    fn sorted_scores(&self) -> Vec<f64> {
        let mut scores = self.window_scores();
        scores.sort_by(f64::total_cmp);
        scores
    }
}

/// [`conformal_quantile`] on scores sorted ascending: one index, for ACI's per-tuple lookups.
fn sorted_quantile(sorted: &[f64], alpha: f64) -> f64 {
    if alpha >= 1.0 {
        return 0.0;
    }
    let k = conformal_rank(sorted.len(), alpha);
    if k == 0 || k > sorted.len() {
        return f64::INFINITY;
    }
    sorted[k - 1]
}

/// Where quantile tracking starts: the set's conformal quantile, or its largest finite score
/// when the level asks for more tuples than the set holds; 1 for a set with no positive finite
/// score. Always positive and finite, so the multiplicative steps keep it so.
fn tracking_start(scores: &mut [f64], alpha: f64) -> f64 {
    let q = quantile_in_place(scores, alpha);
    if q.is_finite() && q > 0.0 {
        return q;
    }
    scores
        .iter()
        .copied()
        .filter(|s| s.is_finite() && *s > 0.0)
        .max_by(f64::total_cmp)
        .unwrap_or(1.0)
}

/// The `p`-quantile of values sorted ascending, interpolated linearly between order statistics
/// (numpy's default); `None` for no values. An infinite neighbour gives infinity, not NaN.
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    let rank = p.clamp(0.0, 1.0) * last as f64;
    let (lo, hi) = (sorted[rank.floor() as usize], sorted[rank.ceil() as usize]);
    let frac = rank - rank.floor();
    Some(if lo == hi || frac == 0.0 {
        lo
    } else {
        lo + frac * (hi - lo)
    })
}

/// Serde for an f64 that may be `+inf`: stored as `null`, because JSON has no infinity and
/// serde_json would write `null` anyway but then refuse to read it back.
mod infinite_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        v.is_finite().then_some(*v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, RngCore, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn tuple(value: f32, target: f32, sigma: f32) -> CalibrationTuple {
        CalibrationTuple {
            value,
            target,
            sigma,
        }
    }

    /// A tuple whose score (eq. 4) is exactly `score`, with sigma = 1.
    fn scored(score: f32) -> CalibrationTuple {
        tuple(0.0, score, 1.0)
    }

    fn ranks(n: usize) -> Vec<f64> {
        (1..=n).map(|i| i as f64).collect()
    }

    fn config(alpha: f64, n_cal: usize, n_min: usize, n_update: usize) -> CalibratorConfig {
        CalibratorConfig {
            alpha,
            n_cal,
            n_min,
            n_update,
            mode: CalibrationMode::Window,
            set: CalibrationSet::Fifo,
            conformal: true,
        }
    }

    #[test]
    fn conformity_score_is_eq_4_with_the_sigma_floor() {
        assert_eq!(conformity_score(&tuple(1.0, 3.0, 0.5)), 4.0);
        assert_eq!(conformity_score(&tuple(3.0, 1.0, 0.5)), 4.0);
        let floored = conformity_score(&tuple(0.0, 2.0, 0.0));
        assert!((floored - 2e6).abs() < 1e-3, "{floored}");
        assert_eq!(conformity_score(&tuple(f32::NAN, 1.0, 1.0)), f64::INFINITY);
    }

    #[test]
    fn quantile_is_the_kth_smallest_with_k_ceil_one_minus_alpha_times_n_plus_one() {
        // Scores 1..=n, so the returned value is k itself.
        assert_eq!(conformal_quantile(&ranks(9), 0.1), 9.0); // k = 9: the max
        assert_eq!(conformal_quantile(&ranks(10), 0.1), 10.0); // k = ceil(9.9) = 10
        assert_eq!(conformal_quantile(&ranks(19), 0.1), 18.0); // k = 18
        assert_eq!(conformal_quantile(&ranks(100), 0.3), 71.0); // k = ceil(70.7) = 71
        assert_eq!(conformal_quantile(&ranks(1000), 0.05), 951.0); // k = ceil(950.95) = 951
    }

    #[test]
    fn quantile_is_infinite_when_k_exceeds_n() {
        assert_eq!(conformal_quantile(&[], 0.1), f64::INFINITY);
        assert_eq!(conformal_quantile(&ranks(5), 0.1), f64::INFINITY); // k = 6 > 5
        assert_eq!(conformal_quantile(&ranks(98), 0.01), f64::INFINITY); // k = 99 > 98
        assert_eq!(conformal_quantile(&ranks(99), 0.01), 99.0);
        assert_eq!(conformal_quantile(&ranks(50), 0.0), f64::INFINITY);
        assert_eq!(conformal_quantile(&ranks(50), -0.2), f64::INFINITY);
        assert_eq!(conformal_quantile(&ranks(50), f64::NAN), f64::INFINITY);
    }

    #[test]
    fn quantile_at_level_one_or_more_is_zero() {
        assert_eq!(conformal_quantile(&ranks(50), 1.0), 0.0);
        assert_eq!(conformal_quantile(&ranks(50), 1.3), 0.0);
        assert_eq!(conformal_quantile(&[], 1.0), 0.0);
    }

    #[test]
    fn rank_survives_products_that_land_a_hair_above_an_integer() {
        // The naive ceiling is off by one here: (1 - 0.7) * 10 = 3.0000000000000004.
        let alpha = std::hint::black_box(0.7f64);
        assert_eq!(((1.0 - alpha) * 10.0).ceil(), 4.0);
        assert_eq!(conformal_rank(9, 0.7), 3);
        assert_eq!(conformal_quantile(&ranks(9), 0.7), 3.0);
    }

    #[test]
    fn quantile_ignores_input_order_and_leaves_the_input_alone() {
        let scores = [7.0, 2.0, 9.0, 1.0, 5.0, 3.0, 8.0, 4.0, 6.0, 10.0];
        let before = scores;
        assert_eq!(conformal_quantile(&scores, 0.5), 6.0); // k = ceil(5.5) = 6
        assert_eq!(conformal_quantile(&scores, 0.1), 10.0);
        assert_eq!(scores, before);
    }

    #[test]
    fn quantile_counts_duplicates_as_separate_scores() {
        let scores = [2.0, 3.0, 1.0, 2.0, 2.0, 3.0, 2.0, 1.0, 3.0, 2.0];
        // Sorted: 1 1 2 2 2 2 2 3 3 3; k = ceil(0.5 * 11) = 6 -> 2; k = ceil(0.2 * 11) = 3 -> 2.
        assert_eq!(conformal_quantile(&scores, 0.5), 2.0);
        assert_eq!(conformal_quantile(&scores, 0.8), 2.0);
        assert_eq!(conformal_quantile(&scores, 0.3), 3.0); // k = 8
    }

    /// Split conformal on exchangeable data: P(test score <= q) = k / (n + 1) exactly (continuous
    /// scores, k <= n), which is >= 1 - alpha. Checked with one binomial band per alpha.
    #[test]
    fn coverage_on_exchangeable_data_matches_split_conformal_theory() {
        // n + 1 = 105 makes k / (n + 1) land strictly above 1 - alpha for most alphas.
        const N: usize = 104;
        const TRIALS: usize = 20_000;
        const BAND_SE: f64 = 4.5;
        let alphas = [0.01, 0.05, 0.1, 0.2, 0.3];
        let mut rng = ChaCha8Rng::seed_from_u64(0xC0FFEE);
        // One u64 per draw, split into sigma and an exponential error magnitude whose scale
        // (sigma^1.5) the uncertainty head only partly tracks: ChaCha is slow in a debug build.
        let draw = |rng: &mut ChaCha8Rng| {
            let bits = rng.next_u64();
            let unit = |half: u64| (half as f64 + 0.5) / 4_294_967_296.0;
            let sigma = 0.2 + 2.8 * unit(bits >> 32);
            let error = -unit(bits & 0xFFFF_FFFF).ln() * sigma.powf(1.5);
            conformity_score(&tuple(0.0, error as f32, sigma as f32))
        };
        let mut hits = [0usize; 5];
        let mut cal = vec![0.0; N];
        for _ in 0..TRIALS {
            cal.iter_mut().for_each(|s| *s = draw(&mut rng));
            let test = draw(&mut rng);
            for (hit, &alpha) in hits.iter_mut().zip(&alphas) {
                *hit += usize::from(test <= conformal_quantile(&cal, alpha));
            }
        }
        for (&hit, &alpha) in hits.iter().zip(&alphas) {
            let k = conformal_rank(N, alpha);
            assert!(k <= N, "alpha {alpha}: pick N so the quantile is finite");
            let theory = k as f64 / (N + 1) as f64;
            assert!(theory >= 1.0 - alpha);
            let band = BAND_SE * (theory * (1.0 - theory) / TRIALS as f64).sqrt();
            let empirical = hit as f64 / TRIALS as f64;
            assert!(
                (empirical - theory).abs() <= band,
                "alpha {alpha}: coverage {empirical} vs theory {theory} +- {band}"
            );
            assert!(
                empirical >= 1.0 - alpha - band,
                "alpha {alpha}: coverage {empirical}"
            );
        }
    }

    #[test]
    fn q_hat_starts_at_one_with_an_empty_window() {
        let cal = Calibrator::new(CalibratorConfig::default());
        assert_eq!(cal.q_hat(), 1.0);
        assert_eq!(cal.window_len(), 0);
        assert_eq!(cal.coverage_window(), None);
        assert_eq!(cal.coverage_online_cumulative(), None);
        assert_eq!(cal.alpha_t(), 0.1);
        assert_eq!(cal.interval(2.0, 0.5), (1.5, 2.5));
    }

    #[test]
    fn q_hat_waits_for_n_min_tuples() {
        let mut cal = Calibrator::new(config(0.5, 500, 100, 1));
        let batch: Vec<_> = (0..50).map(|i| scored(i as f32 / 10.0)).collect();
        assert!(!cal.observe_rollout(&batch, 5).q_updated);
        assert_eq!(cal.q_hat(), 1.0);
        // The 5 episodes kept counting, so reaching n_min is enough.
        assert!(cal.observe_rollout(&batch, 0).q_updated);
        assert_eq!(cal.window_len(), 100);
        assert_ne!(cal.q_hat(), 1.0);
    }

    #[test]
    fn q_hat_is_recomputed_every_n_update_finished_episodes() {
        let mut cal = Calibrator::new(config(0.1, 500, 1, 15));
        let batch: Vec<_> = (0..20).map(|i| scored(i as f32 + 5.0)).collect();
        assert!(!cal.observe_rollout(&batch, 7).q_updated);
        assert!(!cal.observe_rollout(&batch, 7).q_updated);
        assert_eq!(cal.q_hat(), 1.0);
        assert!(cal.observe_rollout(&batch, 1).q_updated); // 15 episodes
        let q = cal.q_hat();
        assert_eq!(q, 23.0); // n = 60, k = ceil(54.9) = 55 -> 55th of three copies of 5..=24
        assert!(!cal.observe_rollout(&batch, 14).q_updated); // the counter was reset
        assert_eq!(cal.q_hat(), q);
        assert!(cal.observe_rollout(&batch, 1).q_updated);
    }

    #[test]
    fn window_keeps_the_newest_n_cal_tuples() {
        let mut cal = Calibrator::new(config(0.1, 5, 1, 1));
        for start in [0, 3, 6] {
            let batch: Vec<_> = (start..start + 3).map(|i| scored(i as f32)).collect();
            cal.observe_rollout(&batch, 0);
        }
        let kept: Vec<f32> = cal.window.iter().map(|t| t.target).collect();
        assert_eq!(kept, [4.0, 5.0, 6.0, 7.0, 8.0]);

        // One rollout longer than the window keeps its own newest tuples.
        let long: Vec<_> = (100..112).map(|i| scored(i as f32)).collect();
        cal.observe_rollout(&long, 0);
        let kept: Vec<f32> = cal.window.iter().map(|t| t.target).collect();
        assert_eq!(kept, [107.0, 108.0, 109.0, 110.0, 111.0]);
    }

    #[test]
    fn online_coverage_uses_the_q_hat_in_force_before_the_rollout_enters() {
        let mut cal = Calibrator::new(config(0.5, 500, 1, 0));
        let batch = [scored(0.5), scored(1.5), scored(2.5), scored(3.5)];
        let first = cal.observe_rollout(&batch, 0);
        // q = 1.0 covers 1 of 4, although the window then yields q = 2.5 (k = ceil(2.5) = 3).
        assert_eq!(first.coverage_online, 0.25);
        assert_eq!(first.mean_width, 2.0);
        assert!(first.q_updated);
        assert_eq!(cal.q_hat(), 2.5);
        let second = cal.observe_rollout(&batch, 0);
        assert_eq!(second.coverage_online, 0.75);
        assert_eq!(second.mean_width, 5.0);
        assert_eq!(second.median_width, 5.0);
        assert_eq!(second.infinite_share, 0.0);
        // The first rollout met the initial q = 1, not one calibrated on data: burn-in.
        assert!(!first.calibrated && second.calibrated);
        assert_eq!(cal.coverage_online_cumulative(), Some(0.75));
    }

    #[test]
    fn the_online_record_leaves_out_the_burn_in_and_reports_the_spread_of_rollouts() {
        let mut cal = Calibrator::new(config(0.5, 4, 4, 2));
        // Two rollouts of 2 fill the set to n_min = 4 and finish n_update = 2 episodes: both
        // are burn-in.
        for _ in 0..2 {
            assert!(
                !cal.observe_rollout(&[scored(1.0), scored(3.0)], 1)
                    .calibrated
            );
        }
        assert_eq!(cal.online_record().rollouts, 0);
        assert_eq!(cal.coverage_online_cumulative(), None);
        assert_eq!(cal.q_hat(), 3.0); // k = ceil(2.5) = 3 of [1, 1, 3, 3]
        // No episode ends, so q-hat stays 3: coverage 1, 1/2, 0 and 1/2 of four rollouts.
        let rollouts: [&[f32]; 4] = [&[1.0, 2.0], &[2.0, 9.0], &[9.0, 9.0], &[1.0, 9.0]];
        for scores in rollouts {
            let batch: Vec<_> = scores.iter().map(|&s| scored(s)).collect();
            assert!(cal.observe_rollout(&batch, 0).calibrated);
        }
        let record = cal.online_record();
        assert_eq!(record.rollouts, 4);
        assert_eq!(record.coverage, Some(0.5));
        assert_eq!(record.coverage_delayed, Some(0.5));
        assert_eq!(record.coverage_median, Some(0.5));
        assert_eq!(record.coverage_q25, Some(0.375));
        assert_eq!(record.coverage_q75, Some(0.625));
        assert_eq!(record.infinite_share, Some(0.0));
        assert_eq!(record.width_median, Some(6.0)); // 2 q sigma
    }

    #[test]
    fn a_spread_set_takes_evenly_spaced_tuples_of_a_long_rollout() {
        let mut cfg = config(0.1, 4, 1, 1);
        cfg.set = CalibrationSet::Spread;
        let mut cal = Calibrator::new(cfg);
        let long: Vec<_> = (0..16).map(|i| scored(i as f32)).collect();
        cal.observe_rollout(&long, 0);
        let kept: Vec<f32> = cal.window.iter().map(|t| t.target).collect();
        assert_eq!(kept, [2.0, 6.0, 10.0, 14.0]);
        // A rollout shorter than N_cal enters whole, pushing out the oldest.
        cal.observe_rollout(&[scored(100.0), scored(101.0)], 0);
        let kept: Vec<f32> = cal.window.iter().map(|t| t.target).collect();
        assert_eq!(kept, [10.0, 14.0, 100.0, 101.0]);
    }

    #[test]
    fn percentile_interpolates_between_order_statistics_like_numpy() {
        let xs = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(percentile(&xs, 0.5), Some(3.0));
        assert_eq!(percentile(&xs, 0.25), Some(1.75));
        assert_eq!(percentile(&xs, 1.0), Some(8.0));
        assert_eq!(percentile(&[5.0], 0.3), Some(5.0));
        assert_eq!(percentile(&[], 0.5), None);
        let inf = f64::INFINITY;
        assert_eq!(percentile(&[1.0, inf, inf], 0.5), Some(inf));
        assert_eq!(percentile(&[1.0, 2.0, inf], 0.75), Some(inf));
    }

    #[test]
    fn window_coverage_is_at_least_one_minus_alpha_after_an_update_on_it() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0f32, 2.0).expect("valid normal");
        for alpha in [0.01, 0.05, 0.1, 0.2, 0.3] {
            let mut cal = Calibrator::new(config(alpha, 500, 100, 15));
            let batch: Vec<_> = (0..700)
                .map(|_| {
                    tuple(
                        1.0,
                        1.0 + noise.sample(&mut rng),
                        rng.random_range(0.1..2.0),
                    )
                })
                .collect();
            assert!(cal.observe_rollout(&batch, 15).q_updated);
            let coverage = cal.coverage_window().expect("window is full");
            assert!(coverage >= 1.0 - alpha, "alpha {alpha}: {coverage}");
            assert_eq!(coverage, conformal_rank(500, alpha) as f64 / 500.0);
        }
    }

    #[test]
    fn ablation_without_conformal_keeps_q_at_one_and_still_measures_coverage() {
        let mut cfg = config(0.1, 50, 1, 1);
        cfg.conformal = false;
        cfg.mode = CalibrationMode::Aci { eta: 0.05 };
        let mut cal = Calibrator::new(cfg);
        let batch = [scored(0.5), scored(3.0)];
        for _ in 0..10 {
            let report = cal.observe_rollout(&batch, 3);
            assert!(!report.q_updated);
            assert_eq!(report.coverage_online, 0.5);
        }
        assert_eq!(cal.q_hat(), 1.0);
        assert_eq!(cal.alpha_t(), 0.1);
        assert_eq!(cal.coverage_online_cumulative(), Some(0.5));
        assert_eq!(cal.coverage_window(), Some(0.5));
    }

    #[test]
    fn an_infinite_q_hat_gives_infinite_intervals_and_widths_and_survives_a_checkpoint() {
        // n = 5 < k = 6 at alpha = 0.1.
        let mut cal = Calibrator::new(config(0.1, 5, 1, 0));
        let batch: Vec<_> = (0..5).map(|i| scored(i as f32)).collect();
        cal.observe_rollout(&batch, 0);
        assert_eq!(cal.q_hat(), f64::INFINITY);
        assert_eq!(cal.interval(0.0, 1.0), (f64::NEG_INFINITY, f64::INFINITY));
        assert_eq!(cal.interval(0.0, 0.0), (f64::NEG_INFINITY, f64::INFINITY));
        let report = cal.observe_rollout(&batch, 0);
        assert_eq!(report.mean_width, f64::INFINITY);
        assert_eq!(report.coverage_online, 1.0);

        let json = serde_json::to_string(&cal).expect("serialize");
        let restored: Calibrator = serde_json::from_str(&json).expect("deserialize");
        assert_eq!(restored.q_hat(), f64::INFINITY);
        assert_eq!(restored.window_len(), 5);
        assert_eq!(
            restored.coverage_online_cumulative(),
            cal.coverage_online_cumulative()
        );
    }

    #[test]
    fn a_checkpointed_calibrator_resumes_identically() {
        let mut cfg = config(0.1, 40, 10, 2);
        cfg.mode = CalibrationMode::Aci { eta: 0.02 };
        let mut cal = Calibrator::new(cfg);
        let batch: Vec<_> = (0..30).map(|i| scored((i % 7) as f32 * 0.4)).collect();
        cal.observe_rollout(&batch, 3);
        let mut restored: Calibrator =
            serde_json::from_str(&serde_json::to_string(&cal).expect("serialize"))
                .expect("deserialize");
        for _ in 0..3 {
            assert_eq!(
                restored.observe_rollout(&batch, 1),
                cal.observe_rollout(&batch, 1)
            );
            assert_eq!(restored.q_hat(), cal.q_hat());
            assert_eq!(restored.alpha_t(), cal.alpha_t());
        }
    }

    #[test]
    fn calibration_modes_and_sets_serialize_by_name_and_old_configs_read_as_fifo() {
        assert_eq!(
            serde_json::to_string(&CalibrationMode::Window).expect("serialize"),
            r#""window""#
        );
        let aci: CalibrationMode =
            serde_json::from_str(r#"{"aci":{"eta":0.01}}"#).expect("deserialize");
        assert_eq!(aci, CalibrationMode::Aci { eta: 0.01 });
        let tracking = CalibrationMode::QuantileTracking { lr: 0.02 };
        assert_eq!(
            serde_json::to_string(&tracking).expect("serialize"),
            r#"{"quantile_tracking":{"lr":0.02}}"#
        );
        assert_eq!(
            serde_json::to_string(&CalibrationSet::ALL).expect("serialize"),
            r#"["fifo","spread"]"#
        );
        // A checkpoint written before calibration sets existed.
        let old: CalibratorConfig = serde_json::from_str(
            r#"{"alpha":0.1,"n_cal":500,"n_min":100,"n_update":15,"mode":"window","conformal":true}"#,
        )
        .expect("deserialize");
        assert_eq!(old, CalibratorConfig::default());
    }

    /// A set of scores 1..=10 (n = 10), then tuples that must each meet the level left by the
    /// tuple before them.
    #[test]
    fn aci_steps_its_level_after_every_tuple_and_reads_the_sets_quantile_at_it() {
        let mut cfg = config(0.1, 10, 10, 1_000);
        cfg.mode = CalibrationMode::Aci { eta: 0.1 };
        let mut cal = Calibrator::new(cfg);
        let set: Vec<_> = (1..=10).map(|i| scored(i as f32)).collect();
        assert!(!cal.observe_rollout(&set, 0).calibrated);
        assert_eq!(cal.q_hat(), 10.0); // k = ceil(0.9 * 11) = 10
        assert_eq!(cal.alpha_t(), 0.1);
        let report = cal.observe_rollout(&[scored(20.0), scored(20.0), scored(0.5)], 0);
        // 1st: q = 10 misses, alpha_t = 0.1 + 0.1 (0.1 - 1) = 0.01, where k = 11 > n: q = inf.
        // 2nd: covered by the infinite interval, alpha_t = 0.02: k = ceil(0.98 * 11) = 11, inf.
        // 3rd: covered, alpha_t = 0.03.
        assert!(report.calibrated);
        assert!((report.coverage_online - 2.0 / 3.0).abs() < 1e-12);
        assert!((report.infinite_share - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(report.mean_width, f64::INFINITY);
        assert_eq!(report.median_width, f64::INFINITY);
        assert!((cal.alpha_t() - 0.03).abs() < 1e-12);
        let record = cal.online_record();
        assert_eq!((record.rollouts, record.width_median), (1, None));
        // Against the rollout's starting q = 10 only the last tuple is covered.
        assert!((record.coverage_delayed.unwrap() - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn quantile_tracking_steps_the_log_of_q_after_every_tuple() {
        let mut cfg = config(0.1, 2, 2, 1_000);
        cfg.mode = CalibrationMode::QuantileTracking { lr: 0.5 };
        let mut cal = Calibrator::new(cfg.clone());
        cal.observe_rollout(&[scored(1.0), scored(3.0)], 0);
        // k = 3 > n = 2: q starts at the largest score.
        assert_eq!(cal.q_hat(), 3.0);
        let report = cal.observe_rollout(&[scored(4.0), scored(0.5)], 0);
        // Miss: q = 3 e^(0.5 * 0.9); covered: q = 3 e^(0.45 - 0.05) = 3 e^0.4.
        assert_eq!(report.coverage_online, 0.5);
        assert!((cal.q_hat() - 3.0 * 0.4f64.exp()).abs() < 1e-12);
        assert_eq!(report.infinite_share, 0.0);
        // The set moved on, but tracking does not restart from it.
        cal.observe_rollout(&[scored(100.0), scored(100.0)], 0);
        assert!((cal.q_hat() - 3.0 * 1.3f64.exp()).abs() < 1e-9);

        // A long covered stretch shrinks q towards 0 without reaching it.
        let mut cal = Calibrator::new(cfg);
        cal.observe_rollout(&[scored(1.0), scored(3.0)], 0);
        cal.observe_rollout(&[scored(0.0); 1_000], 0);
        assert!(cal.q_hat() > 0.0 && cal.q_hat() < 1e-10, "{}", cal.q_hat());
    }

    #[test]
    fn quantile_tracking_survives_a_diverged_stream() {
        let mut cfg = config(0.1, 2, 2, 1_000);
        cfg.mode = CalibrationMode::QuantileTracking { lr: 1.0 };
        let mut cal = Calibrator::new(cfg);
        cal.observe_rollout(&[scored(1.0), scored(3.0)], 0);
        // NaN values score infinity: every tuple misses (ln q + 0.9), q grows until the clamp.
        cal.observe_rollout(&[tuple(f32::NAN, 0.0, 1.0); 100], 0);
        assert_eq!(cal.q_hat(), 1e30);
        let binds = cal.online_record().clamp_binds;
        assert!(
            binds > 0 && binds < 100,
            "the clamp bound at the last steps: {binds}"
        );
        // Once the stream recovers, q comes back down to the scores (ln q - 0.1 per hit).
        cal.observe_rollout(&[scored(0.5); 1_000], 0);
        assert!((0.1..10.0).contains(&cal.q_hat()), "{}", cal.q_hat());
    }

    #[test]
    fn aci_counts_a_level_of_one_or_more_as_a_miss_even_for_a_zero_score() {
        let mut cfg = config(0.5, 2, 2, 1_000);
        cfg.mode = CalibrationMode::Aci { eta: 1.0 };
        let mut cal = Calibrator::new(cfg);
        cal.observe_rollout(&[scored(0.0), scored(0.0)], 0);
        // A covered zero score raises alpha_t from 0.5 to 1.0; at 1.0 the set is empty, a miss
        // that brings it back to 0.5; then covered again. Counted as covered, the second zero
        // would have pushed alpha_t on to 1.5 and 2.5.
        let report = cal.observe_rollout(&[scored(0.0), scored(0.0), scored(0.0)], 0);
        assert!((report.coverage_online - 2.0 / 3.0).abs() < 1e-12);
        assert!((cal.alpha_t() - 1.0).abs() < 1e-12, "{}", cal.alpha_t());
    }

    /// A checkpoint from before the burn-in flag: a full set counts as calibrated, the no-conformal
    /// ablation always does, and a short set is still in its burn-in.
    #[test]
    fn an_old_checkpoint_without_the_burn_in_flag_resumes_sensibly() {
        let old = |conformal: bool, tuples: usize, n_update: usize| {
            let mut cfg = config(0.1, 10, 4, n_update);
            cfg.conformal = conformal;
            let mut cal = Calibrator::new(cfg);
            let batch: Vec<_> = (0..tuples).map(|i| scored(i as f32)).collect();
            cal.observe_rollout(&batch, 1);
            let mut json = serde_json::to_value(&cal).unwrap();
            json.as_object_mut().unwrap().remove("calibrated");
            let restored: Calibrator = serde_json::from_value(json).unwrap();
            restored.is_calibrated()
        };
        assert!(old(true, 6, 1));
        assert!(!old(true, 2, 1));
        assert!(old(false, 2, 1));
        // A full set whose window is still waiting for N_update episodes: q-hat is still 1.
        assert!(!old(true, 6, 5));
    }

    #[test]
    fn the_tracked_window_steps_its_factor_once_per_rollout_on_the_rollouts_miscoverage() {
        let mut cfg = config(0.5, 4, 4, 1_000);
        cfg.mode = CalibrationMode::TrackedWindow { eta: 1.0 };
        let mut cal = Calibrator::new(cfg);
        let set = [scored(1.0), scored(2.0), scored(3.0), scored(4.0)];
        cal.observe_rollout(&set, 0);
        assert_eq!(cal.q_hat(), 3.0); // k = ceil(0.5 * 5) = 3, factor 1
        // q = 3 for the whole rollout: 1 of 4 covered, err 0.75; ln c = 0.75 - 0.5 = 0.25.
        let far = [scored(2.0), scored(5.0), scored(6.0), scored(7.0)];
        let report = cal.observe_rollout(&far, 0);
        assert_eq!(report.coverage_online, 0.25);
        // The set is now `far`: its quantile 6, times e^0.25.
        assert!(
            (cal.q_hat() - 6.0 * 0.25f64.exp()).abs() < 1e-12,
            "{}",
            cal.q_hat()
        );
        assert_eq!(cal.online_record().coverage_delayed, Some(0.25));
    }

    fn drifting_stream(growth: f64, rollouts: usize, len: usize) -> Vec<Vec<CalibrationTuple>> {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let noise = Normal::new(0.0f64, 1.0).expect("valid normal");
        (0..rollouts)
            .map(|r| {
                let scale = (growth * r as f64).exp();
                (0..len)
                    .map(|_| {
                        let sigma = rng.random_range(0.5..1.5);
                        let error = scale * sigma * noise.sample(&mut rng);
                        tuple(0.0, error as f32, sigma as f32)
                    })
                    .collect()
            })
            .collect()
    }

    /// Online record of `mode` on `stream`, 15 episodes per rollout so the window follows every
    /// rollout.
    fn run_online(
        mode: CalibrationMode,
        alpha: f64,
        stream: &[Vec<CalibrationTuple>],
    ) -> OnlineRecord {
        let mut cfg = config(alpha, 500, 100, 15);
        cfg.mode = mode;
        let mut cal = Calibrator::new(cfg);
        for batch in stream {
            cal.observe_rollout(batch, 15);
        }
        cal.online_record()
    }

    /// Errors whose scale grows every rollout while sigma does not keep up: the window's q-hat
    /// lags and undercovers; both online methods hold long-run coverage. ACI has Gibbs & Candes'
    /// bound, whatever the stream: |coverage - (1 - alpha)| <= (max(alpha, 1 - alpha) + eta) /
    /// (eta T), 0.0028 here (T = 998 * 64 tuples after the burn-in). Quantile tracking, whose ln q
    /// moves by `lr` per unit of miscoverage, must lag a growth of the scores' log by g per
    /// rollout of n tuples by a miscoverage of about g / (n lr) = 0.0125: allowed 1.5 times that.
    #[test]
    fn aci_and_quantile_tracking_hold_long_run_coverage_on_a_drifting_stream() {
        let alpha = 0.1;
        let eta = 0.005;
        let (growth, len, lr) = (0.04, 64, 0.05);
        let stream = drifting_stream(growth, 1_000, len);
        let target = 1.0 - alpha;
        let gap = |r: &OnlineRecord| (r.coverage.expect("counted rollouts") - target).abs();
        let window = run_online(CalibrationMode::Window, alpha, &stream);
        let aci = run_online(CalibrationMode::Aci { eta }, alpha, &stream);
        let tracking = run_online(CalibrationMode::QuantileTracking { lr }, alpha, &stream);
        let tracked_window =
            run_online(CalibrationMode::TrackedWindow { eta: 1.0 }, alpha, &stream);
        // Moving only between rollouts, it is scored as a deployment would see it.
        assert_eq!(tracked_window.coverage, tracked_window.coverage_delayed);
        // The telescoping bound holds only if each step used the miscoverage it counted.
        let tracked_gap = gap(&tracked_window);
        assert!(
            tracked_gap <= LOG_FACTOR_BOUND / tracked_window.rollouts as f64,
            "tracked window off by {tracked_gap}"
        );
        assert!(
            tracked_gap < gap(&window),
            "{tracked_gap} vs {}",
            gap(&window)
        );
        let bound = (0.9 + eta) / (eta * (aci.rollouts as usize * len) as f64);
        assert!(gap(&aci) <= bound, "ACI off by {} > {bound}", gap(&aci));
        let lag = growth / (len as f64 * lr);
        assert!(
            gap(&tracking) <= 1.5 * lag,
            "tracking off by {} > 1.5 x {lag}",
            gap(&tracking)
        );
        assert!(
            gap(&window) > 0.03,
            "the drift should defeat the window: {}",
            gap(&window)
        );
        assert_eq!(tracking.infinite_share, Some(0.0));
        assert!(
            aci.infinite_share.expect("counted") < 0.05,
            "ACI infinite share {:?}",
            aci.infinite_share
        );
    }

    /// The per-rollout variants, fed the deployable error, on the drifting stream: q moves only
    /// between rollouts, so what they are scored on is what a deployment sees. The per-rollout
    /// ACI has Gibbs & Candes' bound with rollouts for tuples, (max(alpha, 1 - alpha) + eta) /
    /// (eta R); the per-rollout tracking lags a growth of g per rollout of the scores' log by
    /// about g / lr (0.04 here); the tracked window's telescoping bound holds, its clamp never
    /// having bound.
    #[test]
    fn the_per_rollout_variants_hold_long_run_coverage_as_deployed() {
        let alpha = 0.1;
        let (growth, eta, lr) = (0.04, 0.5, 1.0);
        let stream = drifting_stream(growth, 1_000, 64);
        let gap = |r: &OnlineRecord| (r.coverage.expect("counted rollouts") - 0.9).abs();
        let aci = run_online(CalibrationMode::AciPerRollout { eta }, alpha, &stream);
        let tracking = run_online(
            CalibrationMode::QuantileTrackingPerRollout { lr },
            alpha,
            &stream,
        );
        let tracked_window =
            run_online(CalibrationMode::TrackedWindow { eta: 1.0 }, alpha, &stream);
        for record in [&aci, &tracking, &tracked_window] {
            assert_eq!(record.coverage, record.coverage_delayed);
            assert_eq!(record.clamp_binds, 0);
        }
        let bound = (0.9 + eta) / (eta * aci.rollouts as f64);
        assert!(gap(&aci) <= bound, "ACI off by {} > {bound}", gap(&aci));
        assert!(
            gap(&tracking) <= 1.5 * growth / lr,
            "tracking off by {}",
            gap(&tracking)
        );
        let window = run_online(CalibrationMode::Window, alpha, &stream);
        assert!(gap(&aci) < gap(&window) && gap(&tracking) < gap(&window));
    }
}
