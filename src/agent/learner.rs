//! The learner: the networks (actor, critic, uncertainty head), their optimiser and the devices
//! they run on. An update (Algorithm 1, lines 12-15, the loss of eq. 7) is the only thing that
//! changes it; acting, the critic pass and evaluation read it without autodiff. PPO and CP-PPO
//! are one code path, the CP-PPO terms switched by the config.

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};
use rand_chacha::ChaCha8Rng;

use super::adam::Adam;
use super::checkpoint::{Checkpoint, load_record, model_spec};
use super::config::TrainConfig;
use super::device::device_for;
use super::error::TrainError;
use super::loss::{LossWeights, MinibatchData, Outputs, UpdateStats, loss_gradient};
use super::model::{ActorCritic, ModelSpec, to_host};
use super::rollout::{RolloutBuffer, normalize_advantages};
use super::stop::StopSignal;

/// SB3's PPO: torch's Adam with eps 1e-5.
const ADAM_EPSILON: f32 = 1e-5;

pub struct Learner {
    /// On the autodiff device.
    model: ActorCritic,
    optim: Adam,
    spec: ModelSpec,
    infer_device: Device,
    train_device: Device,
}

impl Learner {
    /// Fresh networks, initialised from `rng` (a run's first draws), and a fresh Adam.
    pub fn new(config: &TrainConfig, rng: &mut ChaCha8Rng) -> Result<Learner, TrainError> {
        let spec = model_spec(config)?;
        let infer_device = device_for(config.backend)?;
        let train_device = infer_device.clone().autodiff();
        Ok(Learner {
            model: ActorCritic::new(&spec, rng, &train_device),
            optim: Adam::new(ADAM_EPSILON),
            spec,
            infer_device,
            train_device,
        })
    }

    /// The networks and Adam's state of a checkpoint.
    pub fn restore(&mut self, checkpoint: &Checkpoint) -> Result<(), TrainError> {
        self.model = load_record(&self.spec, checkpoint.model_record(), &self.train_device)?;
        self.optim = Adam::from_bytes(checkpoint.optimizer())
            .map_err(|e| TrainError::Checkpoint(format!("optimizer: {e}")))?;
        Ok(())
    }

    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    /// Where acting, the critic pass and evaluation run.
    pub fn infer_device(&self) -> &Device {
        &self.infer_device
    }

    /// The networks without autodiff.
    pub fn acting(&self) -> ActorCritic {
        self.model.valid()
    }

    /// Algorithm 1, lines 12-15: `n_epochs` passes of minibatch SGD over the rollout at the
    /// conformal quantile `q_hat` in force. The loss (eq. 7) and its gradient with respect to
    /// the networks' outputs come from `loss`; here the graph carries them from the outputs
    /// back to the parameters, and Adam steps. None when abandoned on `stop` between two
    /// minibatches.
    pub fn update(
        &mut self,
        buffer: &RolloutBuffer,
        q_hat: f64,
        config: &TrainConfig,
        rng: &mut ChaCha8Rng,
        stop: &StopSignal,
    ) -> Option<UpdateStats> {
        let weights = LossWeights {
            clip_range: config.clip_range,
            vf_coef: config.vf_coef,
            ent_coef: config.ent_coef,
            exploration_lambda: config.adaptive_entropy.then_some(config.exploration_lambda),
        };
        let mut stats = Vec::new();
        for _ in 0..config.n_epochs {
            for indices in buffer.minibatch_indices(config.batch_size, rng) {
                if stop.is_abandoned() {
                    return None;
                }
                let (obs, batch) = gather(
                    buffer,
                    &indices,
                    config.normalize_advantage,
                    &self.train_device,
                );
                let heads = self.model.forward(obs, config.detach_uncertainty);
                let log_std = self.model.log_std();
                let outputs = Outputs {
                    policy: to_host(heads.policy.clone()),
                    value: to_host(heads.value.clone()),
                    sigma_logit: heads.sigma_logit.clone().map(to_host),
                    log_std: log_std.clone().map(to_host).unwrap_or_default(),
                };
                let gradient = loss_gradient(&self.spec.policy, &outputs, &batch, q_hat, &weights);
                // Every term has L's gradient with respect to the parameters behind its output.
                let mut loss = linear_term(heads.policy, gradient.policy)
                    .add(linear_term(heads.value, gradient.value));
                if let (Some(z), Some(slope)) = (heads.sigma_logit, gradient.sigma_logit) {
                    loss = loss.add(linear_term(z, slope));
                }
                if let (Some(log_std), Some(slope)) = (log_std, gradient.log_std) {
                    loss = loss.add(linear_term(log_std, slope));
                }
                let grads = GradientsParams::from_grads(loss.backward(), &self.model);
                // The step maps every parameter to a new tensor; the clone only counts references.
                self.model = self.optim.step(
                    self.model.clone(),
                    &grads,
                    config.learning_rate,
                    config.max_grad_norm,
                );
                stats.push(gradient.stats);
            }
        }
        Some(UpdateStats::mean(&stats))
    }

    /// The networks as a burn record (a checkpoint's model section).
    pub fn model_bytes(&self) -> Result<Vec<u8>, TrainError> {
        Ok(self
            .model
            .clone()
            .into_record()
            .into_bytes()
            .map_err(|e| TrainError::Checkpoint(format!("{e:?}")))?
            .to_vec())
    }

    /// Adam's state (a checkpoint's optimizer section).
    pub fn optimizer_bytes(&self) -> Vec<u8> {
        self.optim.to_bytes()
    }
}

/// sum(output * slope): its gradient with respect to `output` is `slope`.
fn linear_term<const D: usize>(output: Tensor<D>, slope: Vec<f32>) -> Tensor<1> {
    let slope = Tensor::<D>::from_data(TensorData::new(slope, output.dims()), &output.device());
    output.mul(slope).sum()
}

/// The minibatch's observations on the device, and the rest of it on the host.
fn gather(
    buffer: &RolloutBuffer,
    indices: &[usize],
    normalize: bool,
    device: &Device,
) -> (Tensor<2>, MinibatchData) {
    let rows = |data: &[f32], width: usize| -> Vec<f32> {
        indices
            .iter()
            .flat_map(|&i| data[i * width..(i + 1) * width].iter().copied())
            .collect()
    };
    let mut advantages = rows(&buffer.advantages, 1);
    if normalize {
        normalize_advantages(&mut advantages);
    }
    let obs = Tensor::from_data(
        TensorData::new(
            rows(&buffer.obs, buffer.obs_dim),
            [indices.len(), buffer.obs_dim],
        ),
        device,
    );
    let batch = MinibatchData {
        actions: rows(&buffer.actions, buffer.action_width),
        old_log_probs: rows(&buffer.log_probs, 1),
        advantages,
        returns: rows(&buffer.returns, 1),
    };
    (obs, batch)
}
