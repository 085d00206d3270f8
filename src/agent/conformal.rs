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

/// Eq. 4's epsilon: the floor on sigma(s), so a near-zero uncertainty cannot blow a score up to infinity.
const SIGMA_FLOOR: f64 = 1e-6;

/// Relative slack taken off `(1 - alpha)(n + 1)` before the ceiling: products such as
/// `(1 - 0.7) * 10 = 3.0000000000000004` must give k = 3, not 4. Far above f64 rounding error,
/// far below any real distance from an integer that a user-chosen alpha produces.
const RANK_SLACK: f64 = 1e-12;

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

/// Eq. 4: `|V - G| / max(sigma, 1e-6)`.
///
/// A NaN (a diverged network) scores `f64::INFINITY`: it is never covered by a finite q and it
/// sorts as the least conforming tuple, so q-hat is never NaN.
pub fn conformity_score(t: &CalibrationTuple) -> f64 {
    score(t.value.into(), t.target.into(), t.sigma.into())
}

/// Eq. 4 on plain numbers, for a training tuple and a certified state alike. A NaN sigma is
/// checked on its own, since `f64::max` would floor it to 1e-6.
pub(super) fn score(value: f64, target: f64, sigma: f64) -> f64 {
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

/// Eq. 5: `(V - q * sigma, V + q * sigma)`, with sigma floored at eq. 4's 1e-6 so the interval is
/// exactly the set of targets whose score is `<= q` (and `inf * 0` cannot produce NaN bounds).
pub fn interval(value: f64, sigma: f64, q: f64) -> (f64, f64) {
    let half = q * floored_sigma(sigma);
    (value - half, value + half)
}

/// The tie rule of this module: covered iff score <= q.
fn is_covered(t: &CalibrationTuple, q: f64) -> bool {
    conformity_score(t) <= q
}

/// How q-hat follows the stream.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CalibrationMode {
    /// The paper's sliding window: q-hat at the fixed level alpha over the newest N_cal tuples.
    Window,
    /// Beyond the paper: adaptive conformal inference (Gibbs & Candes 2021), which moves the level
    /// `alpha_t` by `eta * (alpha - err)` after every rollout so long-run coverage holds under drift.
    Aci {
        /// Step size of the level update (per rollout).
        eta: f64,
    },
}

/// Calibration hyperparameters (Algorithm 1's "Require" line; defaults from paper Table 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibratorConfig {
    /// Target miscoverage rate alpha.
    pub alpha: f64,
    /// Window capacity N_cal (FIFO, newest tuples kept).
    pub n_cal: usize,
    /// Minimum window size N_min before q-hat is ever recomputed.
    pub n_min: usize,
    /// Recompute q-hat every N_update finished episodes.
    pub n_update: usize,
    /// Fixed-level window or ACI.
    pub mode: CalibrationMode,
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
            conformal: true,
        }
    }
}

/// What observing one rollout reports.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RolloutCalibration {
    /// Fraction of this rollout's tuples covered by the q-hat in force before they entered the
    /// window: out of sample, the honest coverage. NaN for an empty rollout.
    pub coverage_online: f64,
    /// Mean interval width `2 * q * max(sigma, 1e-6)` (eq. 6) over this rollout's tuples with that
    /// same q; `f64::INFINITY` when q is infinite, NaN for an empty rollout.
    pub mean_width: f64,
    /// Whether q-hat was recomputed at the end of this rollout.
    pub q_updated: bool,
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
        self.covered += u64::from(covered);
        self.total += 1;
    }
}

/// The calibration window and q-hat of Algorithm 1, with its coverage bookkeeping. Serializable as a
/// whole so a resumed run continues with the same window, q-hat, episode counter and ACI level.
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
    /// Out-of-sample coverage over all rollouts so far.
    online: CoverageMeter,
    /// ACI's current level; stays at `alpha` in Window mode.
    alpha_t: f64,
}

impl Calibrator {
    /// Empty window, q-hat = 1.0 (Algorithm 1 line 1).
    pub fn new(cfg: CalibratorConfig) -> Self {
        Self {
            window: VecDeque::with_capacity(cfg.n_cal),
            q_hat: 1.0,
            episodes_since_update: 0,
            online: CoverageMeter::new(),
            alpha_t: cfg.alpha,
            cfg,
        }
    }

    /// Algorithm 1 lines 5-11 for one PPO rollout (`tuples` in time order, oldest first):
    /// 1. online coverage of these tuples under the q-hat in force (before they can influence it);
    /// 2. in Aci mode, `alpha_t <- alpha_t + eta * (alpha - err)` with err this rollout's online
    ///    miscoverage fraction (Gibbs & Candes 2021, one step per rollout);
    /// 3. push the tuples into the FIFO window, keeping only the newest `n_cal` (line 8);
    /// 4. add `finished_episodes` to the episode counter; once it reaches `n_update` and the window
    ///    holds `n_min` tuples (line 9), recompute q-hat from the window's scores (line 10) at level
    ///    `alpha_t` and reset the counter. Episodes finished while the window is still short keep
    ///    counting, so the first update comes as soon as the window is full enough.
    ///
    /// With `conformal == false` q-hat stays 1.0 and `alpha_t` stays `alpha`; coverage is measured.
    pub fn observe_rollout(
        &mut self,
        tuples: &[CalibrationTuple],
        finished_episodes: usize,
    ) -> RolloutCalibration {
        let q = self.q_hat;
        let mut covered = 0usize;
        let mut width_sum = 0.0;
        for t in tuples {
            let hit = is_covered(t, q);
            covered += usize::from(hit);
            self.online.record(hit);
            width_sum += 2.0 * q * floored_sigma(t.sigma.into());
        }
        let n = tuples.len() as f64;
        let coverage_online = covered as f64 / n;

        if let CalibrationMode::Aci { eta } = self.cfg.mode
            && self.cfg.conformal
            && !tuples.is_empty()
        {
            let err = 1.0 - coverage_online;
            // Without clamping, ACI keeps alpha_t in [-eta, 1 + eta] by itself when q-hat follows
            // alpha_t every rollout (level <= 0 covers everything, level >= 1 nothing). q-hat only
            // follows on the N_update schedule, so clamp to that range to stop a stale q-hat from
            // winding alpha_t up without bound.
            self.alpha_t = (self.alpha_t + eta * (self.cfg.alpha - err)).clamp(-eta, 1.0 + eta);
        }

        let keep = tuples.len().min(self.cfg.n_cal);
        for t in &tuples[tuples.len() - keep..] {
            if self.window.len() == self.cfg.n_cal {
                self.window.pop_front();
            }
            self.window.push_back(*t);
        }

        self.episodes_since_update += finished_episodes;
        let q_updated = self.cfg.conformal
            && self.episodes_since_update >= self.cfg.n_update
            && self.window.len() >= self.cfg.n_min;
        if q_updated {
            let mut scores = self.window_scores();
            self.q_hat = quantile_in_place(&mut scores, self.alpha_t);
            self.episodes_since_update = 0;
        }

        RolloutCalibration {
            coverage_online,
            mean_width: if q.is_infinite() {
                f64::INFINITY
            } else {
                width_sum / n
            },
            q_updated,
        }
    }

    /// The conformal quantile q-hat in force.
    pub fn q_hat(&self) -> f64 {
        self.q_hat
    }

    /// Eq. 5 at the q-hat in force: see [`interval`].
    pub fn interval(&self, value: f64, sigma: f64) -> (f64, f64) {
        interval(value, sigma, self.q_hat)
    }

    /// In-sample coverage: the fraction of the window's own scores `<= q-hat`; `None` while empty.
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

    /// Cumulative out-of-sample coverage over every rollout observed; `None` before any tuple.
    pub fn coverage_online_cumulative(&self) -> Option<f64> {
        self.online.fraction()
    }

    /// Tuples currently in the window (at most `n_cal`).
    pub fn window_len(&self) -> usize {
        self.window.len()
    }

    /// The level q-hat is computed at: ACI's `alpha_t`, or `alpha` in Window mode.
    pub fn alpha_t(&self) -> f64 {
        self.alpha_t
    }

    fn window_scores(&self) -> Vec<f64> {
        self.window.iter().map(conformity_score).collect()
    }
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
        assert_eq!(cal.coverage_online_cumulative(), Some(0.5));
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
    fn calibration_mode_serializes_as_window_or_aci() {
        assert_eq!(
            serde_json::to_string(&CalibrationMode::Window).expect("serialize"),
            r#""window""#
        );
        let aci: CalibrationMode =
            serde_json::from_str(r#"{"aci":{"eta":0.01}}"#).expect("deserialize");
        assert_eq!(aci, CalibrationMode::Aci { eta: 0.01 });
    }

    #[test]
    fn aci_level_moves_against_miscoverage() {
        let mut cfg = config(0.1, 100, 1, 1_000);
        cfg.mode = CalibrationMode::Aci { eta: 0.1 };
        let mut cal = Calibrator::new(cfg);
        // Every tuple missed (score 5 > q = 1): alpha_t <- 0.1 + 0.1 * (0.1 - 1) = 0.01.
        cal.observe_rollout(&[scored(5.0); 4], 0);
        assert!((cal.alpha_t() - 0.01).abs() < 1e-12);
        // Every tuple covered: alpha_t <- 0.01 + 0.1 * 0.1 = 0.02.
        cal.observe_rollout(&[scored(0.5); 4], 0);
        assert!((cal.alpha_t() - 0.02).abs() < 1e-12);
        // A stale q-hat keeps missing: alpha_t bottoms out at -eta instead of winding up.
        for _ in 0..100 {
            cal.observe_rollout(&[scored(5.0); 4], 0);
        }
        assert_eq!(cal.alpha_t(), -0.1);
    }

    /// Errors whose scale grows every rollout while sigma does not keep up: the window's q-hat lags
    /// and undercovers, ACI moves its level until long-run coverage is back at 1 - alpha. With q-hat
    /// refreshed every rollout, Gibbs & Candes' bound gives |coverage - (1 - alpha)| <=
    /// (max(alpha, 1 - alpha) + eta) / (eta * T) = 0.019 here, whatever the stream.
    #[test]
    fn aci_holds_long_run_coverage_on_a_drifting_stream_where_the_window_undercovers() {
        const ROLLOUTS: usize = 1_000;
        const ROLLOUT_LEN: usize = 64;
        const GROWTH: f64 = 0.04; // error scale x e^0.04 per rollout
        let alpha = 0.1;
        let run = |mode: CalibrationMode| {
            let mut cfg = config(alpha, 500, 100, 15);
            cfg.mode = mode;
            let mut cal = Calibrator::new(cfg);
            let mut rng = ChaCha8Rng::seed_from_u64(42);
            let noise = Normal::new(0.0f64, 1.0).expect("valid normal");
            for r in 0..ROLLOUTS {
                let scale = (GROWTH * r as f64).exp();
                let batch: Vec<_> = (0..ROLLOUT_LEN)
                    .map(|_| {
                        let sigma = rng.random_range(0.5..1.5);
                        tuple(
                            0.0,
                            (scale * sigma * noise.sample(&mut rng)) as f32,
                            sigma as f32,
                        )
                    })
                    .collect();
                // 15 episodes per rollout: q-hat follows every rollout.
                cal.observe_rollout(&batch, 15);
            }
            cal.coverage_online_cumulative().expect("observed rollouts")
        };
        let target = 1.0 - alpha;
        let window_gap = (run(CalibrationMode::Window) - target).abs();
        let aci_gap = (run(CalibrationMode::Aci { eta: 0.05 }) - target).abs();
        assert!(aci_gap <= 0.03, "ACI coverage off by {aci_gap}");
        assert!(aci_gap < window_gap, "ACI {aci_gap} vs window {window_gap}");
        assert!(
            window_gap > 0.03,
            "the drift should defeat the fixed-level window: {window_gap}"
        );
    }
}
