//! The PPO / CP-PPO update: one code path, the CP-PPO terms switched by the config.
//!
//! Loss minimised per minibatch (the paper's eq. 7 with the sign made consistent):
//!   L = -L_CLIP + c1 L_VF + c1 L_UNC - mean((c2 + beta(s)) H(pi(.|s)))
//! with L_CLIP the clipped surrogate (eq. 1), L_VF = mean((G - V)^2) (SB3, no value clipping),
//! L_UNC = mean((sigma - |V - G|)^2) with V and G detached (eq. 3), and beta(s) the adaptive
//! entropy of eq. 6. Vanilla PPO is the case without head and without beta.

use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};
use rand_chacha::ChaCha8Rng;

use super::adam::Adam;
use super::config::TrainConfig;
use super::model::{
    ActionsTensor, ActorCritic, PolicyKind, log_prob_and_entropy, sigmoid, softplus, to_host,
};
use super::rollout::{RolloutBuffer, normalize_advantages};

/// Means over the minibatches of one update, as SB3 logs them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UpdateStats {
    pub policy_loss: f64,
    pub value_loss: f64,
    /// Eq. 3; None without an uncertainty head.
    pub uncertainty_loss: Option<f64>,
    /// Mean policy entropy H(pi(.|s)).
    pub entropy: f64,
    /// Mean adaptive entropy bonus beta(s) (eq. 6); None when adaptive entropy is off.
    pub beta_mean: Option<f64>,
    /// Fraction of samples whose ratio left [1 - eps, 1 + eps].
    pub clip_fraction: f64,
    /// SB3's estimator mean((r - 1) - log r).
    pub approx_kl: f64,
}

/// The hyperparameters of one update, taken once from the config.
struct LossWeights {
    clip_range: f64,
    vf_coef: f64,
    ent_coef: f64,
    /// Some(lambda) when adaptive entropy is on.
    exploration_lambda: Option<f64>,
}

/// Runs `n_epochs` passes of minibatch SGD over the rollout (Algorithm 1, lines 12-15) and
/// returns the updated model. `q_hat` is the conformal quantile in force for this update.
#[allow(clippy::too_many_arguments)]
pub fn update(
    mut model: ActorCritic,
    optim: &mut Adam,
    policy: &PolicyKind,
    buffer: &RolloutBuffer,
    q_hat: f64,
    config: &TrainConfig,
    rng: &mut ChaCha8Rng,
    device: &Device,
) -> (ActorCritic, UpdateStats) {
    let weights = LossWeights {
        clip_range: config.clip_range,
        vf_coef: config.vf_coef,
        ent_coef: config.ent_coef,
        exploration_lambda: config.adaptive_entropy.then_some(config.exploration_lambda),
    };
    let mut sums = StatSums::default();
    for _ in 0..config.n_epochs {
        for indices in buffer.minibatch_indices(config.batch_size, rng) {
            let batch =
                Minibatch::gather(buffer, &indices, config.normalize_advantage, policy, device);
            let (loss, parts) = minibatch_loss(&model, policy, batch, q_hat, &weights);
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(model, &grads, config.learning_rate, config.max_grad_norm);
            sums.add(parts, config.clip_range);
        }
    }
    (model, sums.mean())
}

/// A minibatch uploaded to the device.
struct Minibatch {
    obs: Tensor<2>,
    actions: ActionsTensor,
    old_log_probs: Tensor<2>,
    advantages: Tensor<2>,
    returns: Tensor<2>,
    /// The returns again, on the host, for the uncertainty loss.
    returns_host: Vec<f32>,
}

impl Minibatch {
    fn gather(
        buffer: &RolloutBuffer,
        indices: &[usize],
        normalize: bool,
        policy: &PolicyKind,
        device: &Device,
    ) -> Minibatch {
        let n = indices.len();
        let rows = |data: &[f32], width: usize| -> Vec<f32> {
            indices
                .iter()
                .flat_map(|&i| data[i * width..(i + 1) * width].iter().copied())
                .collect()
        };
        let column = |data: Vec<f32>| Tensor::<2>::from_data(TensorData::new(data, [n, 1]), device);
        let mut advantages = rows(&buffer.advantages, 1);
        let returns = rows(&buffer.returns, 1);
        if normalize {
            normalize_advantages(&mut advantages);
        }
        Minibatch {
            obs: Tensor::from_data(
                TensorData::new(rows(&buffer.obs, buffer.obs_dim), [n, buffer.obs_dim]),
                device,
            ),
            actions: ActionsTensor::from_host(
                policy,
                &rows(&buffer.actions, buffer.action_width),
                device,
            ),
            old_log_probs: column(rows(&buffer.log_probs, 1)),
            advantages: column(advantages),
            returns: column(returns.clone()),
            returns_host: returns,
        }
    }
}

/// The scalar parts of one minibatch's loss, read back once per minibatch.
struct LossParts {
    policy_loss: Tensor<1>,
    value_loss: Tensor<1>,
    uncertainty_loss: Option<f64>,
    entropy: Tensor<1>,
    beta_mean: Option<f64>,
    /// pi_new / pi_old per sample, for SB3's clip fraction and approximate KL.
    ratio: Vec<f32>,
}

fn minibatch_loss(
    model: &ActorCritic,
    policy: &PolicyKind,
    batch: Minibatch,
    q_hat: f64,
    w: &LossWeights,
) -> (Tensor<1>, LossParts) {
    let heads = model.forward(batch.obs);
    let (log_prob, entropy) =
        log_prob_and_entropy(policy, heads.policy, model.log_std(), batch.actions);

    // Eq. 1: the clipped surrogate, maximised, so its negative is minimised.
    let ratio = log_prob.sub(batch.old_log_probs).exp();
    let surrogate = ratio.clone().mul(batch.advantages.clone());
    let clipped = ratio
        .clone()
        .clamp(1.0 - w.clip_range, 1.0 + w.clip_range)
        .mul(batch.advantages);
    let policy_loss = surrogate.min_pair(clipped).mean().neg();

    let value_loss = batch
        .returns
        .clone()
        .sub(heads.value.clone())
        .square()
        .mean();
    let mut loss = policy_loss
        .clone()
        .add(value_loss.clone().mul_scalar(w.vf_coef));

    // Eq. 3: sigma(s) regresses onto the absolute error of the (detached) value prediction.
    // With V and G constants, L_UNC's gradient reaches the network only through the head's
    // pre-softplus output z, as dL/dz = 2 (sigma - |V - G|) sigmoid(z) / n: computed here on the
    // host, it enters the graph as the linear term sum(z * dL/dz), which has that gradient and
    // costs three ops where softplus and the loss took eleven.
    let uncertainty = heads.sigma_logit.map(|logit| {
        let value = to_host(heads.value.clone().detach());
        let head = UncertaintyTerms::new(
            &to_host(logit.clone().detach()),
            &value,
            &batch.returns_host,
            w.vf_coef,
        );
        let rows = head.slope.len();
        let slope = Tensor::<2>::from_data(TensorData::new(head.slope, [rows, 1]), &logit.device());
        (logit.mul(slope).sum(), head.sigma, head.loss)
    });

    // Eq. 6-7: the entropy bonus, per state c2 + beta(s) when adaptive. beta is built from the
    // detached sigma of this minibatch; as a constant of the loss it is computed on the host,
    // which replaces a dozen tiny device ops by one upload.
    let beta = match (w.exploration_lambda, &uncertainty) {
        (Some(lambda), Some((_, sigma, _))) => Some(adaptive_entropy_beta(sigma, q_hat, lambda)),
        _ => None,
    };
    let entropy_bonus = match &beta {
        Some(beta) => {
            let weights: Vec<f32> = beta.iter().map(|b| (b + w.ent_coef) as f32).collect();
            let rows = weights.len();
            let weights =
                Tensor::<2>::from_data(TensorData::new(weights, [rows, 1]), &entropy.device());
            weights.mul(entropy.clone()).mean()
        }
        None => entropy.clone().mean().mul_scalar(w.ent_coef),
    };
    loss = loss.sub(entropy_bonus);
    let uncertainty_loss = match uncertainty {
        Some((linear_term, _, value)) => {
            loss = loss.add(linear_term);
            Some(value)
        }
        None => None,
    };

    let parts = LossParts {
        policy_loss: policy_loss.detach(),
        value_loss: value_loss.detach(),
        uncertainty_loss,
        entropy: entropy.mean().detach(),
        beta_mean: beta.map(|b| b.iter().sum::<f64>() / b.len().max(1) as f64),
        ratio: to_host(ratio.detach()),
    };
    (loss, parts)
}

/// The uncertainty loss of eq. 3 on the host, from the head's pre-softplus outputs z.
struct UncertaintyTerms {
    /// sigma(s) = softplus(z).
    sigma: Vec<f32>,
    /// d(vf_coef * L_UNC)/dz per sample.
    slope: Vec<f32>,
    /// L_UNC = mean((sigma - |V - G|)^2).
    loss: f64,
}

impl UncertaintyTerms {
    fn new(z: &[f32], value: &[f32], returns: &[f32], vf_coef: f64) -> UncertaintyTerms {
        let n = z.len() as f64;
        let sigma: Vec<f32> = z.iter().copied().map(softplus).collect();
        let mut squares = 0.0;
        let slope = (0..z.len())
            .map(|i| {
                let residual = sigma[i] as f64 - (value[i] - returns[i]).abs() as f64;
                squares += residual * residual;
                (vf_coef * 2.0 * residual * sigmoid(z[i]) as f64 / n) as f32
            })
            .collect();
        UncertaintyTerms {
            sigma,
            slope,
            loss: squares / n,
        }
    }
}

/// Eq. 6: beta(s) = lambda * (w - w_min) / (w_max - w_min + 1e-6) over the minibatch, with
/// w(s) = 2 q sigma(s). Note that q cancels up to the 1e-6: beta is, in effect,
/// lambda * minmax(sigma). An infinite q (k > n) is taken in that limit.
fn adaptive_entropy_beta(sigma: &[f32], q_hat: f64, lambda: f64) -> Vec<f64> {
    let scale = if q_hat.is_finite() { 2.0 * q_hat } else { 1.0 };
    let widths: Vec<f64> = sigma.iter().map(|&s| scale * s as f64).collect();
    let (w_min, w_max) = widths
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &w| {
            (lo.min(w), hi.max(w))
        });
    widths
        .iter()
        .map(|w| lambda * (w - w_min) / (w_max - w_min + 1e-6))
        .collect()
}

/// Running sums of the minibatch losses.
#[derive(Default)]
struct StatSums {
    n: usize,
    policy_loss: f64,
    value_loss: f64,
    uncertainty_loss: Option<f64>,
    entropy: f64,
    beta_mean: Option<f64>,
    clip_fraction: f64,
    approx_kl: f64,
}

impl StatSums {
    fn add(&mut self, parts: LossParts, clip_range: f64) {
        let read = |t: Tensor<1>| t.into_scalar::<f32>() as f64;
        self.n += 1;
        self.policy_loss += read(parts.policy_loss);
        self.value_loss += read(parts.value_loss);
        if let Some(u) = parts.uncertainty_loss {
            *self.uncertainty_loss.get_or_insert(0.0) += u;
        }
        self.entropy += read(parts.entropy);
        if let Some(b) = parts.beta_mean {
            *self.beta_mean.get_or_insert(0.0) += b;
        }
        let n = parts.ratio.len().max(1) as f64;
        let clipped = parts
            .ratio
            .iter()
            .filter(|&&r| (r as f64 - 1.0).abs() > clip_range)
            .count();
        self.clip_fraction += clipped as f64 / n;
        // SB3's low-variance estimator of KL(old || new): mean((r - 1) - ln r).
        self.approx_kl += parts
            .ratio
            .iter()
            .map(|&r| (r as f64 - 1.0) - (r as f64).ln())
            .sum::<f64>()
            / n;
    }

    fn mean(self) -> UpdateStats {
        let n = self.n.max(1) as f64;
        UpdateStats {
            policy_loss: self.policy_loss / n,
            value_loss: self.value_loss / n,
            uncertainty_loss: self.uncertainty_loss.map(|s| s / n),
            entropy: self.entropy / n,
            beta_mean: self.beta_mean.map(|s| s / n),
            clip_fraction: self.clip_fraction / n,
            approx_kl: self.approx_kl / n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::activation::softplus;

    /// The host's slope is the gradient autodiff takes of vf_coef * mean((softplus(z) - |V - G|)^2).
    #[test]
    fn uncertainty_slope_is_the_gradient_of_the_loss() {
        let device = crate::agent::trainer::device_for(crate::agent::BackendKind::Flex)
            .expect("flex")
            .autodiff();
        let z = vec![-3.0f32, -0.5, 0.0, 0.7, 2.5, 12.0];
        let value = vec![1.0f32, -2.0, 0.5, 3.0, 0.0, 4.0];
        let returns = vec![1.5f32, 1.0, 0.5, -1.0, 2.0, 20.0];
        let terms = UncertaintyTerms::new(&z, &value, &returns, 0.5);

        let column = |v: &[f32]| Tensor::<2>::from_data(TensorData::new(v.to_vec(), [6, 1]), &device);
        let logit = column(&z).require_grad();
        let error = column(&value).sub(column(&returns)).abs();
        let sigma = softplus(logit.clone(), 1.0);
        let loss = sigma.clone().sub(error).square().mean();
        let grads = loss.clone().mul_scalar(0.5).backward();
        let expected = to_host(logit.grad(&grads).expect("z is a leaf"));

        assert!((terms.loss - loss.into_scalar::<f32>() as f64).abs() < 1e-5);
        for (got, want) in terms.sigma.iter().zip(to_host(sigma)) {
            assert!((got - want).abs() <= 1e-6 * want.max(1.0), "sigma {got} {want}");
        }
        for (got, want) in terms.slope.iter().zip(&expected) {
            assert!((got - want).abs() <= 1e-6, "slope {got} {want}");
        }
    }
}
