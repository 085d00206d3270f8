//! The loss of a minibatch as the paper writes it, one line per term, in burn's tensor ops on
//! the networks' outputs: the form to read, and the one that [`super::loss_gradient`]'s
//! hand-derived gradient is checked against (burn differentiates this one).

use burn::tensor::activation::{log_softmax, softplus};
use burn::tensor::{Device, Int, Tensor, TensorData};

use super::{LossWeights, MinibatchData, Outputs, adaptive_entropy_beta};
use crate::agent::model::{HALF_LN_2PI, PolicyKind, to_host};

/// The loss's terms, and its gradient with respect to every output, as burn computes them.
pub struct ReferenceLoss {
    pub total: f32,
    /// -L_CLIP.
    pub policy_loss: f32,
    /// L_VF.
    pub value_loss: f32,
    /// L_UNC; None without an uncertainty head.
    pub uncertainty_loss: Option<f32>,
    /// The mean of S[pi].
    pub entropy: f32,
    pub policy: Vec<f32>,
    pub value: Vec<f32>,
    pub sigma_logit: Option<Vec<f32>>,
    pub log_std: Option<Vec<f32>>,
}

/// The loss of `batch` at the outputs `out`, for `q_hat` the conformal quantile in force, and its
/// gradient; `device` must be an autodiff one.
pub fn reference_loss(
    kind: &PolicyKind,
    out: &Outputs,
    batch: &MinibatchData,
    q_hat: f64,
    w: &LossWeights,
    device: &Device,
) -> ReferenceLoss {
    let n = batch.returns.len();
    let column = |v: &[f32]| Tensor::<2>::from_data(TensorData::new(v.to_vec(), [n, 1]), device);
    let head_dim = kind.head_dim();
    // The leaves: what the networks output on the minibatch.
    let policy = Tensor::<2>::from_data(TensorData::new(out.policy.clone(), [n, head_dim]), device)
        .require_grad();
    let value = column(&out.value).require_grad();
    let z = out.sigma_logit.as_deref().map(|z| column(z).require_grad());
    let log_std = (!out.log_std.is_empty()).then(|| {
        Tensor::<1>::from_data(TensorData::new(out.log_std.clone(), [head_dim]), device)
            .require_grad()
    });
    let (log_prob, entropy) = log_prob_and_entropy(kind, &policy, log_std.as_ref(), batch, device);
    let (returns, advantages) = (column(&batch.returns), column(&batch.advantages));
    let (low, high) = (1.0 - w.clip_range, 1.0 + w.clip_range);

    // eq. 1: r = pi(a|s) / pi_old(a|s), L_CLIP = mean(min(r A, clip(r, 1 - eps, 1 + eps) A)).
    let r = log_prob.sub(column(&batch.old_log_probs)).exp();
    let l_clip = (r.clone().mul(advantages.clone()))
        .min_pair(r.clamp(low, high).mul(advantages))
        .mean();
    // eq. 2: L_VF = mean((G - V)^2), as SB3 (no value clipping).
    let l_vf = returns.clone().sub(value.clone()).square().mean();
    // eq. 3: L_UNC = mean((sigma - |V - G|)^2), sigma = softplus(z) > 0, with V and G fixed.
    let sigma = z.clone().map(|z| softplus(z, 1.0));
    let l_unc = sigma.as_ref().map(|sigma| {
        let error = value.clone().detach().sub(returns).abs();
        sigma.clone().sub(error).square().mean()
    });
    // eq. 6: beta(s) = lambda normalize(w(s)), w(s) = 2 q sigma(s): a weight, held fixed.
    let beta = w
        .exploration_lambda
        .zip(sigma.as_ref())
        .map(|(lambda, sigma)| adaptive_entropy_beta(&to_host(sigma.clone()), q_hat, lambda));
    let entropy_weight: Vec<f32> = (0..n)
        .map(|i| (w.ent_coef + beta.as_ref().map_or(0.0, |b| b[i])) as f32)
        .collect();
    // eq. 2 (PPO) and eq. 7 (CP-PPO) as minimised, the sign of L_VF made consistent (the
    // paper's eq. 7 subtracts it): L = -L_CLIP + c1 L_VF + c1 L_UNC - mean((c2 + beta(s)) S).
    let mut total = l_clip.clone().neg().add(l_vf.clone().mul_scalar(w.vf_coef));
    if let Some(l_unc) = &l_unc {
        total = total.add(l_unc.clone().mul_scalar(w.vf_coef));
    }
    let total = total.sub(column(&entropy_weight).mul(entropy.clone()).mean());

    let grads = total.backward();
    let grad = |leaf: &Tensor<2>| to_host(leaf.grad(&grads).expect("a leaf of the loss"));
    ReferenceLoss {
        total: total.into_scalar::<f32>(),
        policy_loss: l_clip.neg().into_scalar::<f32>(),
        value_loss: l_vf.into_scalar::<f32>(),
        uncertainty_loss: l_unc.map(|l| l.into_scalar::<f32>()),
        entropy: entropy.mean().into_scalar::<f32>(),
        policy: grad(&policy),
        value: grad(&value),
        sigma_logit: z.as_ref().map(grad),
        log_std: log_std.map(|ls| to_host(ls.grad(&grads).expect("a leaf of the loss"))),
    }
}

/// log pi(a | s) and S[pi(. | s)] per sample, as [n, 1] columns.
fn log_prob_and_entropy(
    kind: &PolicyKind,
    policy: &Tensor<2>,
    log_std: Option<&Tensor<1>>,
    batch: &MinibatchData,
    device: &Device,
) -> (Tensor<2>, Tensor<2>) {
    let n = batch.returns.len();
    match kind {
        PolicyKind::Categorical { .. } => {
            let taken: Vec<i64> = batch.actions.iter().map(|&a| a as i64).collect();
            let taken = Tensor::<2, Int>::from_data(TensorData::new(taken, [n, 1]), device);
            let log_p = log_softmax(policy.clone(), 1);
            let entropy = log_p.clone().exp().mul(log_p.clone()).sum_dim(1).neg();
            (log_p.gather(1, taken), entropy)
        }
        PolicyKind::Gaussian { .. } => {
            let head_dim = kind.head_dim();
            let ls = log_std.expect("a Gaussian policy has a log-std").clone();
            let ls = ls.unsqueeze::<2>();
            let actions = Tensor::<2>::from_data(
                TensorData::new(batch.actions.clone(), [n, head_dim]),
                device,
            );
            let standardized = actions.sub(policy.clone()).div(ls.clone().exp());
            let log_p = standardized
                .square()
                .mul_scalar(-0.5)
                .sub(ls.clone())
                .sub_scalar(HALF_LN_2PI)
                .sum_dim(1);
            let entropy = ls.add_scalar(0.5 + HALF_LN_2PI).sum_dim(1).expand([n, 1]);
            (log_p, entropy)
        }
    }
}
