//! Which conformal score a certification serves. The paper's is sigma-normalised,
//! |G - V| / sigma(s), an interval 2 q sigma(s) wide; where sigma(s) says little about the error
//! (Acrobot's), the constant-width |G - V| is narrower at the same coverage, where it says much
//! (Pendulum's) four times wider. `auto` chooses between them on a split of the calibration
//! episodes apart from those that calibrate: the first third select (each score's median width
//! there, q-hat from the same third, at alpha = 0.1), the other two thirds calibrate the chosen
//! score. The choice never sees the calibrating scores, so the split-conformal guarantee holds
//! for the chosen score as for a score fixed in advance, on n - n/3 episodes.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use super::certify::{Certification, DrawnState, median};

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
    /// The narrower of the two on a selection split (see the module).
    Auto,
}

/// The score an `auto` certification chose, and each score's median width on the test
/// episodes, each calibrated on the same calibrating episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ScoreReport {
    pub chosen: ScoreChoice,
    /// Calibration episodes that selected (and then took no part in the calibration).
    pub selection_episodes: usize,
    /// Median width on the test states at alpha = 0.1 of each score: the served one is the
    /// narrower unless the selection split was misled.
    pub sigma_width: Option<f64>,
    pub constant_width: Option<f64>,
}

/// The alpha the selection compares widths at.
const SELECTION_ALPHA: f64 = 0.1;

impl Certification {
    /// The certification as it is served: its episodes read with the score its options ask
    /// for (itself, not a copy, for the default score), and for `auto` the report of the
    /// choice.
    pub fn served(&self) -> (Cow<'_, Certification>, Option<ScoreReport>) {
        match self.options.score {
            ScoreChoice::Sigma => (Cow::Borrowed(self), None),
            ScoreChoice::Constant => (Cow::Owned(self.constant_width()), None),
            ScoreChoice::Auto => {
                let selection = self.calibration.len() / 3;
                let part = |calibration: &[DrawnState]| Certification {
                    calibration: calibration.to_vec(),
                    ..self.clone()
                };
                let (choosing, calibrating) = (
                    part(&self.calibration[..selection]),
                    part(&self.calibration[selection..]),
                );
                let chosen = if width_on(&choosing.constant_width(), Split::Calibration)
                    < width_on(&choosing, Split::Calibration)
                {
                    ScoreChoice::Constant
                } else {
                    ScoreChoice::Sigma
                };
                let report = ScoreReport {
                    chosen,
                    selection_episodes: selection,
                    sigma_width: width_on(&calibrating, Split::Test),
                    constant_width: width_on(&calibrating.constant_width(), Split::Test),
                };
                let served = match chosen {
                    ScoreChoice::Constant => calibrating.constant_width(),
                    _ => calibrating,
                };
                (Cow::Owned(served), Some(report))
            }
        }
    }
}

/// Which states a width is the median over.
#[derive(Clone, Copy)]
enum Split {
    Calibration,
    Test,
}

/// The median of 2 q sigma(s) over the split's states, q-hat at [`SELECTION_ALPHA`] from the
/// certification's calibration states; None without a finite q-hat or states.
fn width_on(certification: &Certification, split: Split) -> Option<f64> {
    let q = certification.quantiles().q_hat(SELECTION_ALPHA)?;
    let states = match split {
        Split::Calibration => &certification.calibration,
        Split::Test => &certification.test,
    };
    let mut widths: Vec<f64> = states.iter().map(|s| 2.0 * q * s.sigma.max(1e-6)).collect();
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
            let (served, report) = auto.served();
            let report = report.unwrap();
            assert_eq!(report.chosen, narrower);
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
        let (plain, report) = sigma.served();
        assert!(report.is_none() && plain.calibration.len() == 900);
        assert!(
            matches!(plain, Cow::Borrowed(_)),
            "the default score serves without a copy"
        );
        let constant = certification(ScoreChoice::Constant, |s| s, 2);
        assert!(
            constant
                .served()
                .0
                .calibration
                .iter()
                .all(|s| s.sigma == 1.0)
        );
    }
}
