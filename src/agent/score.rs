//! Which conformal score a certification serves. The paper's is sigma-normalised,
//! |G - V| / sigma(s), an interval 2 q sigma(s) wide; where sigma(s) says little about the error
//! (Acrobot's), the constant-width |G - V| is narrower at the same coverage, where it says much
//! (Pendulum's) four times wider. Between them, `refit` refits the scale on certification
//! episodes: |G - V| / (a + b sigma(s)), a and b >= 0 the least-squares fit of |G - V| on
//! sigma(s), so that a sigma(s) that ranks the errors only partly still shapes the interval.
//! `refit` and `auto` set the first third of the calibration episodes apart: `refit` fits a and
//! b on it; `auto` fits them on its first half and serves the score of the narrowest median
//! width on its second half (q-hat from that half, at alpha = 0.1), so that the refit's
//! in-sample fit does not flatter it; the other two thirds calibrate the chosen score. Neither
//! the fit nor the choice sees the calibrating scores, so the split-conformal guarantee holds
//! for the served score as for one fixed in advance, on n - n/3 episodes.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use super::certify::{Certification, CertifiedQuantiles, DrawnState, median};

/// What a certification request asks for.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ScoreChoice {
    /// |G - V| / max(sigma(s), 1e-6): the paper's, and every certification's before the
    /// choice existed.
    #[default]
    Sigma,
    /// |G - V|: an interval of the same width everywhere.
    Constant,
    /// |G - V| / (a + b sigma(s)), a and b fitted on a selection split (see the module).
    Refit,
    /// The narrowest of the three on a selection split (see the module).
    Auto,
}

/// What a served interval's half-width is q-hat times: sigma(s), 1, or the refit a + b sigma(s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum IntervalScale {
    Sigma,
    Constant,
    Refit { intercept: f64, slope: f64 },
}

impl IntervalScale {
    /// The scale of a state of this sigma(s) (before the 1e-6 floor every score applies).
    pub fn of(&self, sigma: f64) -> f64 {
        match *self {
            IntervalScale::Sigma => sigma,
            IntervalScale::Constant => 1.0,
            IntervalScale::Refit { intercept, slope } => intercept + slope * sigma,
        }
    }

    /// The least-squares fit of |G - V| on sigma(s) over `states`, with the intercept and the
    /// slope held above 0: a slope at or below 0 (every error zero included) is the constant
    /// score, an intercept at or below 0 the sigma score (a multiple of sigma, which q-hat
    /// absorbs); states with a non-finite error or sigma take no part. The
    /// mean absolute error is the interval's half-width up to a factor for errors of one shape
    /// scaled by a + b sigma(s), and the factor is what q-hat calibrates.
    fn fit(states: &[DrawnState]) -> IntervalScale {
        let points: Vec<(f64, f64)> = states
            .iter()
            .map(|s| (s.sigma, (s.target - s.value).abs()))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        let n = points.len() as f64;
        if points.is_empty() {
            return IntervalScale::Constant;
        }
        let (mean_x, mean_y) = (
            points.iter().map(|p| p.0).sum::<f64>() / n,
            points.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let var_x = points.iter().map(|p| (p.0 - mean_x).powi(2)).sum::<f64>();
        let cov = points
            .iter()
            .map(|p| (p.0 - mean_x) * (p.1 - mean_y))
            .sum::<f64>();
        let slope = if var_x > 0.0 { cov / var_x } else { 0.0 };
        if slope <= 0.0 {
            // Errors that do not grow with sigma: the constant score is the fit.
            return IntervalScale::Constant;
        }
        let intercept = mean_y - slope * mean_x;
        if !(slope.is_finite() && intercept.is_finite()) {
            // Sigmas so large that their variance overflows: nothing to fit on.
            return IntervalScale::Constant;
        }
        if intercept <= 0.0 {
            // Errors at least proportional to sigma: a multiple of sigma, which q-hat absorbs.
            return IntervalScale::Sigma;
        }
        IntervalScale::Refit { intercept, slope }
    }
}

/// What a `refit` or `auto` certification chose and fitted, and each score's median width on
/// the test episodes, each calibrated on the same calibrating episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ScoreReport {
    pub chosen: ScoreChoice,
    /// The scale served: for `refit` (and `auto` when it chose it) the fitted a and b.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<IntervalScale>,
    /// Calibration episodes that fitted and selected (and then took no part in the
    /// calibration).
    pub selection_episodes: usize,
    /// Median width on the test states at alpha = 0.1 of each score: the served one is the
    /// narrowest unless the selection split was misled.
    pub sigma_width: Option<f64>,
    pub constant_width: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refit_width: Option<f64>,
}

/// A certification as it is served: its episodes read with the chosen score's scale, the
/// scale a new state's interval takes, and for `refit` and `auto` the report of the choice.
pub struct Served<'a> {
    pub certification: Cow<'a, Certification>,
    pub scale: IntervalScale,
    pub report: Option<ScoreReport>,
}

/// The alpha the selection compares widths at.
const SELECTION_ALPHA: f64 = 0.1;

impl Certification {
    /// The same episodes scored with `scale` in place of sigma(s); sigma itself needs no copy.
    pub fn rescaled(&self, scale: IntervalScale) -> Cow<'_, Certification> {
        match scale {
            IntervalScale::Sigma => Cow::Borrowed(self),
            _ => Cow::Owned(self.with_states(&self.calibration, &self.test, scale)),
        }
    }

    /// This certification with `calibration` and `test` (states of its own episodes) scored
    /// with `scale`; every other field its own.
    fn with_states(
        &self,
        calibration: &[DrawnState],
        test: &[DrawnState],
        scale: IntervalScale,
    ) -> Certification {
        Certification {
            options: self.options,
            gamma: self.gamma,
            // The constant score's intervals take no sigma.
            uncertainty_head: self.uncertainty_head && scale != IntervalScale::Constant,
            calibration: rescale(calibration, scale),
            test: rescale(test, scale),
            test_observations: self.test_observations.clone(),
            env_steps: self.env_steps,
            seconds: self.seconds,
            env_seconds: self.env_seconds,
            max_abs_reward: self.max_abs_reward,
        }
    }

    /// The certification as it is served: its episodes read with the score its options ask
    /// for (itself, not a copy, for the default score).
    pub fn served(&self) -> Served<'_> {
        let fixed = |scale| Served {
            certification: self.rescaled(scale),
            scale,
            report: None,
        };
        let chosen = match self.options.score {
            ScoreChoice::Sigma => return fixed(IntervalScale::Sigma),
            ScoreChoice::Constant => return fixed(IntervalScale::Constant),
            chosen => chosen,
        };
        let selection = self.calibration.len() / 3;
        let (choosing, calibrating) = self.calibration.split_at(selection);
        let (refit, scale) = match chosen {
            ScoreChoice::Refit => {
                let refit = IntervalScale::fit(choosing);
                (refit, refit)
            }
            // The refit's in-sample width would flatter it: it is fitted on the first half of
            // the selection episodes and the three widths compared on the second.
            _ => {
                let (fitting, comparing) = choosing.split_at(selection / 2);
                let refit = IntervalScale::fit(fitting);
                let chosen = [IntervalScale::Sigma, IntervalScale::Constant, refit]
                    .into_iter()
                    .map(|scale| {
                        let states = rescale(comparing, scale);
                        let width = median_width(&states, &states);
                        (scale, width.unwrap_or(f64::INFINITY))
                    })
                    // The first of equal widths: sigma before constant before the refit.
                    .reduce(|best, next| if next.1 < best.1 { next } else { best })
                    .map_or(IntervalScale::Sigma, |(scale, _)| scale);
                (refit, chosen)
            }
        };
        let test_width =
            |scale| median_width(&rescale(calibrating, scale), &rescale(&self.test, scale));
        let report = ScoreReport {
            chosen: match scale {
                IntervalScale::Sigma => ScoreChoice::Sigma,
                IntervalScale::Constant => ScoreChoice::Constant,
                IntervalScale::Refit { .. } => ScoreChoice::Refit,
            },
            scale: matches!(scale, IntervalScale::Refit { .. }).then_some(scale),
            selection_episodes: selection,
            sigma_width: test_width(IntervalScale::Sigma),
            constant_width: test_width(IntervalScale::Constant),
            refit_width: test_width(refit),
        };
        Served {
            certification: Cow::Owned(self.with_states(calibrating, &self.test, scale)),
            scale,
            report: Some(report),
        }
    }
}

/// `states` with `scale` in place of their sigma.
fn rescale(states: &[DrawnState], scale: IntervalScale) -> Vec<DrawnState> {
    states
        .iter()
        .map(|s| DrawnState {
            sigma: scale.of(s.sigma),
            ..*s
        })
        .collect()
}

/// The median of 2 q sigma(s) over `on`, q-hat at [`SELECTION_ALPHA`] from `calibration`'s
/// scores; None without a finite q-hat or states.
fn median_width(calibration: &[DrawnState], on: &[DrawnState]) -> Option<f64> {
    let q = CertifiedQuantiles::of(calibration, Vec::new(), None).q_hat(SELECTION_ALPHA)?;
    let mut widths: Vec<f64> = on.iter().map(|s| 2.0 * q * s.sigma.max(1e-6)).collect();
    median(&mut widths)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::certify::{CertifiedPolicy, CertifyOptions};
    use rand::{Rng, SeedableRng};

    /// Errors of scale `scale(sigma)`: sigma-shaped when the scale is sigma, flat when it is 1.
    fn certification(score: ScoreChoice, scale: fn(f64) -> f64, seed: u64) -> Certification {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |n: usize| -> Vec<DrawnState> {
            (0..n)
                .map(|step| {
                    let sigma = 0.2 + 2.0 * rng.random::<f64>();
                    DrawnState {
                        value: 0.0,
                        sigma,
                        target: scale(sigma) * (rng.random::<f64>() * 2.0 - 1.0),
                        step,
                    }
                })
                .collect()
        };
        Certification {
            options: CertifyOptions {
                episodes: 900,
                test_episodes: 600,
                seed,
                policy: CertifiedPolicy::Sampled,
                groups: None,
                score,
            },
            gamma: 0.99,
            uncertainty_head: true,
            calibration: draw(900),
            test: draw(600),
            test_observations: Vec::new(),
            env_steps: 0,
            seconds: 0.0,
            env_seconds: 0.0,
            max_abs_reward: None,
        }
    }

    #[test]
    fn auto_serves_the_narrower_score_calibrated_on_the_other_episodes() {
        for (scale, narrower) in [
            ((|s| s) as fn(f64) -> f64, ScoreChoice::Sigma),
            (|_| 1.0, ScoreChoice::Constant),
        ] {
            let auto = certification(ScoreChoice::Auto, scale, 1);
            let served = auto.served();
            let report = served.report.unwrap();
            let served = served.certification;
            // Where sigma or a constant is the true shape, the refit is near it: `auto` may
            // serve either, and what it serves is as narrow on held-out states.
            let served_width = match report.chosen {
                ScoreChoice::Refit => report.refit_width.unwrap(),
                chosen => {
                    assert_eq!(chosen, narrower);
                    match chosen {
                        ScoreChoice::Sigma => report.sigma_width.unwrap(),
                        _ => report.constant_width.unwrap(),
                    }
                }
            };
            let best = report
                .sigma_width
                .unwrap()
                .min(report.constant_width.unwrap());
            assert!(served_width <= 1.03 * best, "{report:?}");
            assert_eq!(report.selection_episodes, 300);
            assert_eq!(
                served.calibration.len(),
                600,
                "the other two thirds calibrate"
            );
            let (sigma, constant) = (report.sigma_width.unwrap(), report.constant_width.unwrap());
            match narrower {
                ScoreChoice::Sigma => assert!(sigma < constant, "{sigma} {constant}"),
                _ => assert!(constant < sigma, "{sigma} {constant}"),
            }
            // Calibrated apart from the choice: the test coverage is at the target.
            let coverage = served.level(0.1).test_coverage.unwrap();
            assert!((0.87..=0.93).contains(&coverage), "{coverage}");
        }
        let sigma = certification(ScoreChoice::Sigma, |s| s, 2);
        let plain = sigma.served();
        assert!(plain.report.is_none() && plain.certification.calibration.len() == 900);
        assert_eq!(plain.scale, IntervalScale::Sigma);
        assert!(
            matches!(plain.certification, Cow::Borrowed(_)),
            "the default score serves without a copy"
        );
        let constant = certification(ScoreChoice::Constant, |s| s, 2);
        let served = constant.served();
        assert_eq!(served.scale, IntervalScale::Constant);
        assert!(
            served
                .certification
                .calibration
                .iter()
                .all(|s| s.sigma == 1.0)
        );
    }

    /// Errors of scale 1 + sigma: neither sigma alone nor a constant shapes them; the refit
    /// finds about a = b = 1, is narrower than both on held-out states at the same coverage,
    /// and `auto` chooses it. Each held-out coverage is at the target.
    #[test]
    fn the_refit_scale_is_narrower_where_sigma_ranks_the_errors_only_partly() {
        let mut widths = [0.0; 3];
        let mut coverage = Vec::new();
        for seed in 0..20 {
            let refit = certification(ScoreChoice::Refit, |s| 1.0 + s, seed);
            let served = refit.served();
            let report = served.report.unwrap();
            let IntervalScale::Refit { intercept, slope } = served.scale else {
                panic!("{:?}", served.scale)
            };
            // E|G - V| = (1 + sigma) E|U| for U uniform on [-1, 1]: a = b, up to the noise.
            assert!(
                intercept > 0.0 && (0.6..1.6).contains(&(slope / intercept)),
                "{intercept} {slope}"
            );
            assert_eq!(report.chosen, ScoreChoice::Refit);
            assert_eq!(served.certification.calibration.len(), 600);
            coverage.push(served.certification.level(0.1).test_coverage.unwrap());
            for (sum, width) in widths.iter_mut().zip([
                report.refit_width,
                report.sigma_width,
                report.constant_width,
            ]) {
                *sum += width.unwrap() / 20.0;
            }
            let auto = certification(ScoreChoice::Auto, |s| 1.0 + s, seed);
            let chosen = auto.served().scale;
            assert!(matches!(chosen, IntervalScale::Refit { .. }), "{chosen:?}");
            // The interval /predict serves is the rescaled calibration's: q (a + b sigma).
            let state = &refit.test[0];
            let q = served.certification.quantiles().q_hat(0.1).unwrap();
            assert_eq!(
                served.certification.test[0].sigma,
                served.scale.of(state.sigma)
            );
            assert!(q.is_finite());
        }
        let [refit, sigma, constant] = widths;
        assert!(
            refit < 0.97 * sigma && refit < 0.97 * constant,
            "{widths:?}"
        );
        let mean = coverage.iter().sum::<f64>() / coverage.len() as f64;
        // 20 x 600 held-out states: the mean coverage's SE is about 0.003.
        assert!((0.89..=0.915).contains(&mean), "{mean} {coverage:?}");
    }

    #[test]
    fn the_fit_keeps_its_coefficients_at_or_above_zero() {
        let state = |sigma: f64, error: f64| DrawnState {
            value: 0.0,
            sigma,
            target: error,
            step: 0,
        };
        // Errors falling with sigma: the constant score.
        let falling: Vec<DrawnState> = (1..=10).map(|i| state(i as f64, 11.0 - i as f64)).collect();
        assert_eq!(IntervalScale::fit(&falling), IntervalScale::Constant);
        // Errors steeper than proportional: the sigma score.
        let steep: Vec<DrawnState> = (1..=4)
            .map(|i| state(i as f64, 3.0 * i as f64 - 2.0))
            .collect();
        assert_eq!(IntervalScale::fit(&steep), IntervalScale::Sigma);
        // Errors 2 + 3 sigma: fitted exactly.
        let affine: Vec<DrawnState> = (1..=4)
            .map(|i| state(i as f64, 2.0 + 3.0 * i as f64))
            .collect();
        assert_eq!(
            IntervalScale::fit(&affine),
            IntervalScale::Refit {
                intercept: 2.0,
                slope: 3.0
            }
        );
        // No errors at all, or nothing finite: the constant score.
        assert_eq!(
            IntervalScale::fit(&[state(1.0, 0.0), state(2.0, 0.0)]),
            IntervalScale::Constant
        );
        assert_eq!(
            IntervalScale::fit(&[state(f64::NAN, 1.0)]),
            IntervalScale::Constant
        );
    }
}
