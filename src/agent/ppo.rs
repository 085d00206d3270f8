//! The PPO / CP-PPO update: one code path, the CP-PPO terms switched by the config. The loss
//! itself (eq. 7) and its gradient with respect to the networks' outputs are in `loss`; this
//! runs the minibatches, the graph from the outputs back to the parameters, and Adam.

use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};
use rand_chacha::ChaCha8Rng;

use super::adam::Adam;
use super::config::TrainConfig;
pub use super::loss::UpdateStats;
use super::loss::{LossWeights, MinibatchData, Outputs, loss_gradient};
use super::model::{ActorCritic, PolicyKind, to_host};
use super::rollout::{RolloutBuffer, normalize_advantages};
use super::stop::StopSignal;

/// Runs `n_epochs` passes of minibatch SGD over the rollout (Algorithm 1, lines 12-15),
/// updating `model` in place. `q_hat` is the conformal quantile in force for this update. An
/// abandon raised on `stop` ends it between two minibatches, without statistics.
#[allow(clippy::too_many_arguments)]
pub fn update(
    model: &mut ActorCritic,
    optim: &mut Adam,
    policy: &PolicyKind,
    buffer: &RolloutBuffer,
    q_hat: f64,
    config: &TrainConfig,
    rng: &mut ChaCha8Rng,
    device: &Device,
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
            let (obs, batch) = gather(buffer, &indices, config.normalize_advantage, device);
            let heads = model.forward(obs);
            let log_std = model.log_std();
            let outputs = Outputs {
                policy: to_host(heads.policy.clone()),
                value: to_host(heads.value.clone()),
                sigma_logit: heads.sigma_logit.clone().map(to_host),
                log_std: log_std.clone().map(to_host).unwrap_or_default(),
            };
            let gradient = loss_gradient(policy, &outputs, &batch, q_hat, &weights);
            // Every term has L's gradient with respect to the parameters behind its output.
            let mut loss = linear_term(heads.policy, gradient.policy)
                .add(linear_term(heads.value, gradient.value));
            if let (Some(z), Some(slope)) = (heads.sigma_logit, gradient.sigma_logit) {
                loss = loss.add(linear_term(z, slope));
            }
            if let (Some(log_std), Some(slope)) = (log_std, gradient.log_std) {
                loss = loss.add(linear_term(log_std, slope));
            }
            let grads = GradientsParams::from_grads(loss.backward(), &*model);
            // The step maps every parameter to a new tensor; the clone only counts references.
            *model = optim.step(
                model.clone(),
                &grads,
                config.learning_rate,
                config.max_grad_norm,
            );
            stats.push(gradient.stats);
        }
    }
    Some(UpdateStats::mean(&stats))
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
