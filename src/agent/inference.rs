//! Inference from a checkpoint: the calibrated value interval of eq. 5 and the policy's action
//! for posted states. Loaded once (no autodiff) and reused for every request.

use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use super::config::BackendKind;
use super::conformal::floored_sigma;
use super::model::{ActorCritic, HostActor, ModelSpec, PolicyKind, argmax, log_normalizer};
use super::trainer::{Checkpoint, TrainError, device_for};

/// The prediction for one state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Prediction {
    /// V(s).
    pub value: f64,
    /// sigma(s); None for a run without an uncertainty head.
    pub sigma: Option<f64>,
    /// V(s) - q * sigma(s) (eq. 5); None without intervals or while q-hat is infinite.
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    /// The deterministic action: an index (discrete) or the clipped mean (continuous).
    pub action: PredictedAction,
    /// The policy's probabilities of each action (discrete envs only).
    pub probabilities: Option<Vec<f64>>,
    /// The conformal quantile the interval was built with.
    pub q_hat: Option<f64>,
    /// The miscoverage rate the quantile targets (coverage 1 - alpha).
    pub alpha: f64,
}

/// The policy's deterministic action: argmax for a discrete env, the mean clipped to the action
/// bounds for a continuous one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum PredictedAction {
    Discrete(u64),
    Continuous(Vec<f64>),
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
}

/// A checkpoint loaded for inference.
pub struct Predictor {
    model: ActorCritic,
    actor: HostActor,
    spec: ModelSpec,
    env: String,
    /// The conformal quantile of the checkpoint; None without (finite) intervals.
    pub q_hat: Option<f64>,
    pub alpha: f64,
    device: Device,
}

impl Predictor {
    pub fn from_checkpoint(checkpoint: &Checkpoint) -> Result<Predictor, TrainError> {
        let config = checkpoint.config();
        // Inference is one small forward per request: the single-threaded backend serves best.
        let device = device_for(BackendKind::Flex).or_else(|_| device_for(config.backend))?;
        let (model, spec) = checkpoint.load_model(&device)?;
        let q_hat = checkpoint
            .calibration()?
            .map(|c| c.q_hat())
            .filter(|q| q.is_finite());
        Ok(Predictor {
            actor: model.host_actor(),
            model,
            spec,
            env: config.env.clone(),
            q_hat,
            alpha: config.alpha,
            device,
        })
    }

    /// Validates the states, then predicts all of them in one batched forward.
    pub fn predict(&self, states: &[Vec<f64>]) -> Result<Vec<Prediction>, StateError> {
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
        let (values, sigmas) = self.model.critic_host(Tensor::from_data(
            TensorData::new(flat, [rows, dim]),
            &self.device,
        ));
        let (actions, probabilities) = match &self.spec.policy {
            PolicyKind::Categorical { n } => {
                let probs: Vec<f32> = policy
                    .chunks(*n)
                    .flat_map(|logits| {
                        let log_z = log_normalizer(logits);
                        logits.iter().map(move |l| (l - log_z).exp())
                    })
                    .collect();
                let actions = probs
                    .chunks(*n)
                    .map(|p| PredictedAction::Discrete(argmax(p) as u64))
                    .collect::<Vec<_>>();
                let probs = probs
                    .chunks(*n)
                    .map(|p| Some(p.iter().map(|&x| x as f64).collect()))
                    .collect();
                (actions, probs)
            }
            PolicyKind::Gaussian { dim, low, high } => {
                let means = policy;
                let actions = means
                    .chunks(*dim)
                    .map(|m| {
                        let clipped: Vec<f64> = m
                            .iter()
                            .zip(low.iter().zip(high))
                            .map(|(&a, (&l, &h))| a.clamp(l, h) as f64)
                            .collect();
                        PredictedAction::Continuous(clipped)
                    })
                    .collect();
                (actions, vec![None; rows])
            }
        };
        Ok(actions
            .into_iter()
            .zip(probabilities)
            .enumerate()
            .map(|(i, (action, probabilities))| {
                let value = values[i] as f64;
                let sigma = sigmas.as_ref().map(|s| s[i] as f64);
                // Without an uncertainty head a calibrated run uses sigma = 1 (plain split conformal).
                let half = self.q_hat.map(|q| q * floored_sigma(sigma.unwrap_or(1.0)));
                Prediction {
                    value,
                    sigma,
                    lower: half.map(|h| value - h),
                    upper: half.map(|h| value + h),
                    action,
                    probabilities,
                    q_hat: self.q_hat,
                    alpha: self.alpha,
                }
            })
            .collect())
    }
}
