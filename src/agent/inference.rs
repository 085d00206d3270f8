//! Inference from a checkpoint: the calibrated value interval of eq. 5 and the policy's action
//! for posted states. Loaded once (no autodiff) and reused for every request.

use serde::{Deserialize, Serialize};

use super::certify::{CertifiedLevel, CertifiedPolicy};
use super::checkpoint::Checkpoint;
use super::config::BackendKind;
use super::conformal::interval;
use super::device::device_for;
use super::error::TrainError;
use super::model::{
    HostActor, HostCritic, ModelSpec, PolicyKind, argmax, clip_action, log_normalizer,
};
use crate::env::remote::wire::WireSpace;

/// The prediction for one state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Prediction {
    /// V(s).
    pub value: f64,
    /// sigma(s); None for a run without an uncertainty head (its intervals take sigma = 1).
    pub sigma: Option<f64>,
    /// V(s) - q * sigma(s) (eq. 5), the interval's lower end for G(s), the discounted
    /// return-to-go under the policy in `distribution`; None without a (finite) q-hat.
    pub lower: Option<f64>,
    /// V(s) + q * sigma(s).
    pub upper: Option<f64>,
    /// The deterministic action: an index (discrete) or the clipped mean (continuous).
    pub action: PredictedAction,
    /// The policy the interval is about: sample from it to run the served policy.
    pub distribution: PolicyDistribution,
    /// The intervals at each of the levels asked for at once (`alphas`), in their order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intervals: Option<Vec<LevelInterval>>,
    /// With a certified interval: the id to post the realized return G(s) under
    /// (`POST /predictions/feedback`), which monitors the certification in use.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prediction_id: Option<String>,
    /// With a Mondrian certification: the state's group, whose own q-hat built its
    /// intervals (`calibration.groups`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<usize>,
}

/// A state's interval at one of several levels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct LevelInterval {
    pub alpha: f64,
    /// True when the interval is the whole line: the calibration has too few episodes for
    /// this alpha (alpha < 1/(n + 1), so q-hat is infinite); lower and upper are then None.
    pub unbounded: bool,
    pub lower: Option<f64>,
    pub upper: Option<f64>,
}

impl Prediction {
    /// The sigma its interval is scaled by: 1 without an uncertainty head.
    pub fn interval_sigma(&self) -> f64 {
        self.sigma.unwrap_or(1.0)
    }

    /// Sets the interval of q-hat `q` at scale `sigma` (None: no finite interval).
    pub fn set_interval(&mut self, q: Option<f64>, sigma: f64) {
        let bounds = q.map(|q| interval(self.value, sigma, q));
        self.lower = bounds.map(|b| b.0);
        self.upper = bounds.map(|b| b.1);
    }

    /// Adds the intervals of `levels` at scale `sigma`: (alpha, its q-hat, None for an
    /// infinite one).
    pub fn add_levels(&mut self, levels: &[(f64, Option<f64>)], sigma: f64) {
        self.intervals = Some(
            levels
                .iter()
                .map(|&(alpha, q)| {
                    let bounds = q.map(|q| interval(self.value, sigma, q));
                    LevelInterval {
                        alpha,
                        unbounded: bounds.is_none(),
                        lower: bounds.map(|b| b.0),
                        upper: bounds.map(|b| b.1),
                    }
                })
                .collect(),
        );
    }
}

/// The policy's deterministic action: argmax for a discrete env, the mean clipped to the action
/// bounds for a continuous one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum PredictedAction {
    Discrete(u64),
    Continuous(Vec<f64>),
}

/// The action distribution of the policy at a state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum PolicyDistribution {
    /// A discrete env: the probability of each action.
    Categorical { probabilities: Vec<f64> },
    /// A continuous env: the diagonal Gaussian *before* clipping; the env receives a sample
    /// clipped to the action bounds (as in training).
    Gaussian { mean: Vec<f64>, std: Vec<f64> },
}

/// Why a batch of states cannot be predicted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    #[error("state {index} has {got} values; {env} expects {expected}")]
    WrongLength {
        index: usize,
        got: usize,
        expected: usize,
        env: String,
    },
    #[error("state {index} holds a non-finite value at position {position}")]
    NonFinite { index: usize, position: usize },
    #[error(
        "state {index} is not a Discrete observation of {env}: give its index (one integer in \
         0..{n}) or its one-hot encoding ({n} values, one of them 1, the others 0)"
    )]
    NotDiscrete { index: usize, n: usize, env: String },
}

/// Where the intervals of a prediction come from: the serving policy of [`Predictor::interval_source`].
/// `L` is what the certified calibration gives at an alpha: its level, or what a server made
/// of it once.
#[derive(Debug, Clone, PartialEq)]
pub enum IntervalSource<L = CertifiedLevel> {
    /// The checkpoint's certified calibration, read at the alpha asked for (the run's when none
    /// was): P(G(s) in interval) >= 1 - alpha for one state drawn uniformly per episode.
    Certified(L),
    /// The training window's q-hat at the run's alpha (None: no finite interval, or a run
    /// without intervals): a diagnostic of training, with no guarantee for the checkpoint.
    Online {
        alpha: f64,
        q_hat: Option<f64>,
        n: Option<usize>,
    },
}

/// An alpha asked of a checkpoint that has no certified calibration of the policy: the
/// training window's q-hat exists at the run's own alpha only, for the sampled policy.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertifiedAlpha(pub f64);

/// A checkpoint loaded for inference, its networks on the host: a request's few rows cost
/// microseconds there, where burn's fixed cost per tensor op would be most of the request; and
/// a state's prediction is the same whatever else the request holds (each row is computed
/// alone, where burn's matmul rounds a row differently with the batch's size).
pub struct Predictor {
    actor: HostActor,
    critic: HostCritic,
    spec: ModelSpec,
    env: String,
    /// A remote env's Discrete observation space (its size), whose states the networks take
    /// one-hot.
    one_hot: Option<usize>,
    /// The training window's q-hat at the checkpoint (the `online` calibration); None without
    /// (finite) intervals.
    pub online_q_hat: Option<f64>,
    /// Tuples in the training window at the checkpoint.
    pub online_n: Option<usize>,
    /// The run's miscoverage rate.
    pub alpha: f64,
}

impl Predictor {
    /// The serving policy: the certified calibration first, at any alpha (`certified` reads
    /// it at one); without one, the training window's q-hat, at the run's own alpha only, and
    /// only for the sampled policy it was measured on (the greedy one then has no interval).
    pub fn interval_source<L>(
        &self,
        certified: Option<impl FnOnce(f64) -> L>,
        alpha: Option<f64>,
        policy: CertifiedPolicy,
    ) -> Result<IntervalSource<L>, UncertifiedAlpha> {
        match (certified, alpha) {
            (Some(level), alpha) => Ok(IntervalSource::Certified(level(
                alpha.unwrap_or(self.alpha),
            ))),
            (None, Some(alpha)) => Err(UncertifiedAlpha(alpha)),
            (None, None) => Ok(IntervalSource::Online {
                alpha: self.alpha,
                q_hat: self
                    .online_q_hat
                    .filter(|_| policy == CertifiedPolicy::Sampled),
                n: self.online_n.filter(|_| policy == CertifiedPolicy::Sampled),
            }),
        }
    }

    pub fn from_checkpoint(checkpoint: &Checkpoint) -> Result<Predictor, TrainError> {
        let config = checkpoint.config();
        // Inference is one small forward per request: the single-threaded backend serves best.
        let device = device_for(BackendKind::Flex).or_else(|_| device_for(config.backend))?;
        let (model, spec) = checkpoint.load_model(&device)?;
        let calibrator = checkpoint.calibration()?;
        let online_q_hat = calibrator
            .as_ref()
            .map(|c| c.q_hat())
            .filter(|q| q.is_finite());
        Ok(Predictor {
            actor: model.host_actor(),
            critic: model.host_critic(),
            one_hot: crate::env::remote::lookup(&config.env).and_then(|known| {
                match known.registration.observation_space {
                    WireSpace::Discrete { n } => Some(n as usize),
                    _ => None,
                }
            }),
            spec,
            env: config.env.clone(),
            online_q_hat,
            online_n: calibrator.as_ref().map(|c| c.window_len()),
            alpha: config.alpha,
        })
    }

    /// Bytes this predictor holds: its parameters, as f32.
    pub fn memory_bytes(&self) -> u64 {
        4 * self.spec.parameter_count() as u64
    }

    /// Multiply-adds of predicting `states` states: one pass of every parameter per state.
    pub fn work(&self, states: usize) -> u64 {
        states as u64 * self.spec.parameter_count() as u64
    }

    /// A Discrete observation's states, each given as its index or one-hot, one-hot.
    fn one_hot_states(&self, states: &[Vec<f64>], n: usize) -> Result<Vec<Vec<f64>>, StateError> {
        states
            .iter()
            .enumerate()
            .map(|(index, state)| {
                let hot = match state[..] {
                    [i] if i.fract() == 0.0 && (0.0..n as f64).contains(&i) => Some(i as usize),
                    _ if state.len() == n
                        && state.iter().all(|&v| v == 0.0 || v == 1.0)
                        && state.iter().filter(|&&v| v == 1.0).count() == 1 =>
                    {
                        state.iter().position(|&v| v == 1.0)
                    }
                    _ => None,
                };
                let hot = hot.ok_or_else(|| StateError::NotDiscrete {
                    index,
                    n,
                    env: self.env.clone(),
                })?;
                let mut one_hot = vec![0.0; n];
                one_hot[hot] = 1.0;
                Ok(one_hot)
            })
            .collect()
    }

    /// Validates the states, then predicts all of them in one batched forward, with intervals
    /// of half-width `q * max(sigma(s), 1e-6)` (no interval when `q` is None).
    pub fn predict(
        &self,
        states: &[Vec<f64>],
        q: Option<f64>,
    ) -> Result<Vec<Prediction>, StateError> {
        let encoded;
        let states = match self.one_hot {
            Some(n) => {
                encoded = self.one_hot_states(states, n)?;
                &encoded[..]
            }
            None => states,
        };
        let dim = self.spec.obs_dim;
        for (index, state) in states.iter().enumerate() {
            if state.len() != dim {
                return Err(StateError::WrongLength {
                    index,
                    got: state.len(),
                    expected: dim,
                    env: self.env.clone(),
                });
            }
            if let Some(position) = state
                .iter()
                .position(|x| !x.is_finite() || x.abs() > f32::MAX as f64)
            {
                return Err(StateError::NonFinite { index, position });
            }
        }
        let rows = states.len();
        let flat: Vec<f32> = states.iter().flatten().map(|&x| x as f32).collect();
        let policy = self.actor.policy(&flat, rows);
        let (values, sigmas) = self.critic.values(&flat, rows);
        let widen = |x: &[f32]| x.iter().map(|&v| v as f64).collect::<Vec<f64>>();
        let heads = policy.chunks(self.spec.policy.head_dim());
        let actions: Vec<(PredictedAction, PolicyDistribution)> = match &self.spec.policy {
            PolicyKind::Categorical { .. } => heads
                .map(|logits| {
                    let log_z = log_normalizer(logits);
                    let probabilities: Vec<f64> =
                        logits.iter().map(|l| ((l - log_z).exp()) as f64).collect();
                    (
                        PredictedAction::Discrete(argmax(logits) as u64),
                        PolicyDistribution::Categorical { probabilities },
                    )
                })
                .collect(),
            PolicyKind::Gaussian { low, high, .. } => {
                let std: Vec<f64> = self.actor.log_std.iter().map(|&l| l.exp() as f64).collect();
                heads
                    .map(|mean| {
                        (
                            PredictedAction::Continuous(widen(&clip_action(mean, low, high))),
                            PolicyDistribution::Gaussian {
                                mean: widen(mean),
                                std: std.clone(),
                            },
                        )
                    })
                    .collect()
            }
        };
        Ok(actions
            .into_iter()
            .enumerate()
            .map(|(i, (action, distribution))| {
                let value = values[i] as f64;
                let sigma = sigmas.as_ref().map(|s| s[i] as f64);
                // Without an uncertainty head the interval has constant width (sigma = 1).
                let bounds = q.map(|q| interval(value, sigma.unwrap_or(1.0), q));
                Prediction {
                    value,
                    sigma,
                    lower: bounds.map(|b| b.0),
                    upper: bounds.map(|b| b.1),
                    action,
                    distribution,
                    intervals: None,
                    prediction_id: None,
                    group: None,
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::config::ConfigOverrides;
    use crate::agent::trainer::Trainer;

    #[test]
    fn a_states_prediction_does_not_depend_on_the_others_in_the_request() {
        let config = ConfigOverrides {
            env: Some("Pendulum-v1".into()),
            ..Default::default()
        }
        .resolve()
        .unwrap();
        let checkpoint = Trainer::new(config).unwrap().checkpoint().unwrap();
        let predictor = Predictor::from_checkpoint(&checkpoint).unwrap();
        let states: Vec<Vec<f64>> = (0..300)
            .map(|i| {
                let theta = i as f64 * 0.021;
                vec![theta.cos(), theta.sin(), (i % 17) as f64 * 0.3 - 2.4]
            })
            .collect();
        let together = predictor.predict(&states, Some(1.7)).unwrap();
        for (state, batched) in states.iter().zip(&together).step_by(23) {
            let alone = predictor
                .predict(std::slice::from_ref(state), Some(1.7))
                .unwrap();
            assert_eq!(&alone[0], batched, "bit for bit");
        }
    }

    #[test]
    fn a_certified_calibration_serves_any_alpha_and_without_one_only_the_runs_own() {
        let config = ConfigOverrides {
            env: Some("CartPole-v1".into()),
            alpha: Some(0.1),
            ..Default::default()
        }
        .resolve()
        .unwrap();
        let checkpoint = Trainer::new(config).unwrap().checkpoint().unwrap();
        let predictor = Predictor::from_checkpoint(&checkpoint).unwrap();
        let level = |alpha: f64| CertifiedLevel {
            alpha,
            q_hat: Some(2.0),
            n: 500,
            test_n: 250,
            test_coverage: None,
            test_coverage_low: None,
            test_coverage_high: None,
            median_width: None,
            coverage_at_95_confidence: None,
            continuation_tail: None,
        };
        let sampled = CertifiedPolicy::Sampled;
        let certified = |alpha| {
            predictor
                .interval_source(Some(&level), alpha, sampled)
                .unwrap()
        };
        assert_eq!(
            certified(Some(0.05)),
            IntervalSource::Certified(level(0.05))
        );
        assert_eq!(
            certified(None),
            IntervalSource::Certified(level(0.1)),
            "the run's alpha"
        );
        let uncertified =
            predictor.interval_source(None::<fn(f64) -> CertifiedLevel>, Some(0.05), sampled);
        assert_eq!(uncertified, Err(UncertifiedAlpha(0.05)));
        assert_eq!(
            predictor.interval_source(None::<fn(f64) -> CertifiedLevel>, None, sampled),
            Ok(IntervalSource::Online {
                alpha: 0.1,
                q_hat: predictor.online_q_hat,
                n: predictor.online_n,
            })
        );
        // The training window measured the sampled policy: the greedy one has no interval.
        assert_eq!(
            predictor.interval_source(
                None::<fn(f64) -> CertifiedLevel>,
                None,
                CertifiedPolicy::Greedy
            ),
            Ok(IntervalSource::Online {
                alpha: 0.1,
                q_hat: None,
                n: None,
            })
        );
    }
}
