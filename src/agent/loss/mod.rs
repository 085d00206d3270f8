//! The loss of one minibatch and its gradient with respect to the networks' outputs, on the host.
//!
//! Minimised (the paper's eq. 7 with the sign made consistent; eq. 2 without the head):
//!   L = -L_CLIP + c1 L_VF + c1 L_UNC - mean((c2 + beta(s)) H(pi(.|s)))
//! with L_CLIP the clipped surrogate (eq. 1), L_VF = mean((G - V)^2) (SB3, no value clipping),
//! L_UNC = mean((sigma - |V - G|)^2) with V and G detached (eq. 3), and beta(s) the adaptive
//! entropy of eq. 6. Vanilla PPO is the case without head and without beta. The loss as the
//! paper writes it, term by term, is [`reference::reference_loss`].
//!
//! L reaches the parameters only through the networks' outputs: the policy head (logits or
//! means), V, the uncertainty head's pre-softplus z, and the log-std. So L and dL/d(output) are
//! computed here, in f64, and the update backpropagates the linear term sum(output * dL/doutput),
//! which has exactly L's gradient with respect to every parameter. Why: written as tensor ops the
//! loss was ~30 ops per minibatch on [64, 1]-sized tensors, each paying the framework's fixed
//! cost twice (forward and backward); here it is two or four copies each way. The tests check the
//! gradient against burn's autodiff of the reference form.

pub mod reference;

use super::model::{HALF_LN_2PI, PolicyKind, log_normalizer, sigmoid, softplus};

/// The hyperparameters of the loss, taken once per update from the config.
pub struct LossWeights {
    pub clip_range: f64,
    pub vf_coef: f64,
    pub ent_coef: f64,
    /// Some(lambda) when adaptive entropy is on.
    pub exploration_lambda: Option<f64>,
}

/// A minibatch of the rollout, on the host.
pub struct MinibatchData {
    /// `PolicyKind::action_width` floats per sample (an index as a float for a categorical).
    pub actions: Vec<f32>,
    pub old_log_probs: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
}

/// The networks' outputs on the minibatch, read back from the graph.
pub struct Outputs {
    /// [batch, head_dim], row-major.
    pub policy: Vec<f32>,
    pub value: Vec<f32>,
    pub sigma_logit: Option<Vec<f32>>,
    /// The Gaussian policy's log-std (empty for a categorical).
    pub log_std: Vec<f32>,
}

/// dL/d(output) for every output, and the minibatch's statistics.
pub struct LossGradient {
    pub policy: Vec<f32>,
    pub value: Vec<f32>,
    pub sigma_logit: Option<Vec<f32>>,
    /// None for a categorical policy.
    pub log_std: Option<Vec<f32>>,
    pub stats: UpdateStats,
}

/// What SB3 logs of a minibatch, plus CP-PPO's terms; an update reports their means.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UpdateStats {
    /// -L_CLIP.
    pub policy_loss: f64,
    pub value_loss: f64,
    /// eq. 3; None without an uncertainty head.
    pub uncertainty_loss: Option<f64>,
    /// Mean policy entropy H(pi(.|s)).
    pub entropy: f64,
    /// Mean adaptive entropy bonus beta(s) (eq. 6); None when adaptive entropy is off.
    pub beta_mean: Option<f64>,
    /// Fraction of samples whose ratio left [1 - eps, 1 + eps].
    pub clip_fraction: f64,
    /// SB3's low-variance estimator of KL(old || new): mean((r - 1) - ln r).
    pub approx_kl: f64,
}

impl UpdateStats {
    /// The first statistic that is not a finite number: a diverged update (the losses are
    /// computed from every parameter, so a NaN or infinite weight shows here too).
    pub fn non_finite(&self) -> Option<&'static str> {
        [
            ("policy loss", Some(self.policy_loss)),
            ("value loss", Some(self.value_loss)),
            ("uncertainty loss", self.uncertainty_loss),
            ("entropy", Some(self.entropy)),
            ("adaptive entropy bonus", self.beta_mean),
            ("approx_kl", Some(self.approx_kl)),
        ]
        .into_iter()
        .find(|(_, v)| v.is_some_and(|v| !v.is_finite()))
        .map(|(name, _)| name)
    }
}

/// L and its gradient with respect to the outputs, for `q_hat` the conformal quantile in force.
pub fn loss_gradient(
    kind: &PolicyKind,
    out: &Outputs,
    batch: &MinibatchData,
    q_hat: f64,
    w: &LossWeights,
) -> LossGradient {
    let n = batch.returns.len();
    let nf = n as f64;
    let head_dim = kind.head_dim();
    let width = kind.action_width();

    let mut value_loss = 0.0;
    let value: Vec<f32> = (0..n)
        .map(|i| {
            let error = out.value[i] as f64 - batch.returns[i] as f64;
            value_loss += error * error;
            (w.vf_coef * 2.0 * error / nf) as f32
        })
        .collect();
    let uncertainty = out
        .sigma_logit
        .as_ref()
        .map(|z| UncertaintyTerms::new(z, &out.value, &batch.returns, w.vf_coef));
    let beta = match (w.exploration_lambda, &uncertainty) {
        (Some(lambda), Some(u)) => Some(adaptive_entropy_beta(&u.sigma, q_hat, lambda)),
        _ => None,
    };

    let mut policy = vec![0.0f32; n * head_dim];
    let mut log_std = match kind {
        PolicyKind::Gaussian { dim, .. } => Some(vec![0.0f64; *dim]),
        PolicyKind::Categorical { .. } => None,
    };
    let (mut policy_loss, mut entropy_sum, mut clipped, mut approx_kl) = (0.0, 0.0, 0usize, 0.0);
    let (low, high) = (1.0 - w.clip_range, 1.0 + w.clip_range);
    for i in 0..n {
        let row = &out.policy[i * head_dim..(i + 1) * head_dim];
        let action = &batch.actions[i * width..(i + 1) * width];
        let (log_prob, entropy) = log_prob_and_entropy(kind, row, action, &out.log_std);
        let advantage = batch.advantages[i] as f64;

        // eq. 1, per sample: -min(r A, clip(r) A). Its gradient flows through r where the
        // unclipped branch is the minimum or r is inside the clip range (there both are r A).
        let ratio = (log_prob - batch.old_log_probs[i] as f64).exp();
        let surrogate = ratio * advantage;
        let clipped_surrogate = ratio.clamp(low, high) * advantage;
        policy_loss -= surrogate.min(clipped_surrogate);
        let through_ratio = surrogate <= clipped_surrogate || (low..=high).contains(&ratio);
        // dL/d(log pi) and dL/dH for this sample.
        let d_log_prob = if through_ratio { -surrogate / nf } else { 0.0 };
        let d_entropy = -(w.ent_coef + beta.as_ref().map_or(0.0, |b| b[i])) / nf;

        entropy_sum += entropy;
        clipped += usize::from((ratio - 1.0).abs() > w.clip_range);
        approx_kl += (ratio - 1.0) - ratio.ln();

        let grad_row = &mut policy[i * head_dim..(i + 1) * head_dim];
        match kind {
            PolicyKind::Categorical { .. } => {
                // d log p_a / d l_j = [j = a] - p_j; dH / d l_j = -p_j (log p_j + H).
                // log pi(a) = l_a - log Z, so log Z comes back exactly from the log-probability.
                let taken = action[0] as usize;
                let log_z = row[taken] as f64 - log_prob;
                for (j, g) in grad_row.iter_mut().enumerate() {
                    let log_p = row[j] as f64 - log_z;
                    let p = log_p.exp();
                    let indicator = if j == taken { 1.0 } else { 0.0 };
                    *g = (d_log_prob * (indicator - p) - d_entropy * p * (log_p + entropy)) as f32;
                }
            }
            PolicyKind::Gaussian { .. } => {
                // With z = (a - mu) / std: d log p / d mu = z / std, d log p / d log std = z^2 - 1,
                // and dH / d log std = 1.
                let grad_log_std = log_std.as_mut().expect("Gaussian");
                for (d, g) in grad_row.iter_mut().enumerate() {
                    let std = (out.log_std[d] as f64).exp();
                    let z = (action[d] as f64 - row[d] as f64) / std;
                    *g = (d_log_prob * z / std) as f32;
                    grad_log_std[d] += d_log_prob * (z * z - 1.0) + d_entropy;
                }
            }
        }
    }

    let (sigma_logit, uncertainty_loss) = match uncertainty {
        Some(u) => (Some(u.slope), Some(u.loss)),
        None => (None, None),
    };
    LossGradient {
        policy,
        value,
        sigma_logit,
        log_std: log_std.map(|g| g.into_iter().map(|x| x as f32).collect()),
        stats: UpdateStats {
            policy_loss: policy_loss / nf,
            value_loss: value_loss / nf,
            uncertainty_loss,
            entropy: entropy_sum / nf,
            beta_mean: beta.map(|b| b.iter().sum::<f64>() / nf),
            clip_fraction: clipped as f64 / nf,
            approx_kl: approx_kl / nf,
        },
    }
}

/// log pi(a | s) and H(pi(. | s)) of one sample, from its row of policy-head output.
fn log_prob_and_entropy(
    kind: &PolicyKind,
    row: &[f32],
    action: &[f32],
    log_std: &[f32],
) -> (f64, f64) {
    match kind {
        PolicyKind::Categorical { .. } => {
            let log_z = log_normalizer(row) as f64;
            let entropy = -row
                .iter()
                .map(|&l| {
                    let log_p = l as f64 - log_z;
                    log_p.exp() * log_p
                })
                .sum::<f64>();
            (row[action[0] as usize] as f64 - log_z, entropy)
        }
        PolicyKind::Gaussian { .. } => {
            let half_ln_2pi = HALF_LN_2PI as f64;
            let mut log_prob = 0.0;
            let mut entropy = 0.0;
            for d in 0..row.len() {
                let ls = log_std[d] as f64;
                let z = (action[d] as f64 - row[d] as f64) / ls.exp();
                log_prob += -0.5 * z * z - ls - half_ln_2pi;
                entropy += ls + 0.5 + half_ln_2pi;
            }
            (log_prob, entropy)
        }
    }
}

/// eq. 3 from the head's pre-softplus outputs z.
struct UncertaintyTerms {
    /// sigma(s) = softplus(z).
    sigma: Vec<f32>,
    /// d(vf_coef * L_UNC)/dz = vf_coef * 2 (sigma - |V - G|) sigmoid(z) / n, with V and G
    /// constants.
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
                let residual = sigma[i] as f64 - (value[i] as f64 - returns[i] as f64).abs();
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

/// eq. 6: beta(s) = lambda * (w - w_min) / (w_max - w_min + 1e-6) over the minibatch, with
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

impl UpdateStats {
    /// The mean of each statistic over the minibatches of an update.
    pub fn mean(all: &[UpdateStats]) -> UpdateStats {
        let n = all.len().max(1) as f64;
        let mean = |f: fn(&UpdateStats) -> f64| all.iter().map(f).sum::<f64>() / n;
        let mean_of_some = |f: fn(&UpdateStats) -> Option<f64>| {
            all.iter().map(f).sum::<Option<f64>>().map(|s| s / n)
        };
        UpdateStats {
            policy_loss: mean(|s| s.policy_loss),
            value_loss: mean(|s| s.value_loss),
            uncertainty_loss: mean_of_some(|s| s.uncertainty_loss),
            entropy: mean(|s| s.entropy),
            beta_mean: mean_of_some(|s| s.beta_mean),
            clip_fraction: mean(|s| s.clip_fraction),
            approx_kl: mean(|s| s.approx_kl),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::reference::reference_loss;
    use super::*;
    use crate::agent::test_support::{assert_close, autodiff_device};

    const N: usize = 8;

    fn weights(adaptive: bool) -> LossWeights {
        LossWeights {
            clip_range: 0.2,
            vf_coef: 0.5,
            ent_coef: 0.01,
            exploration_lambda: adaptive.then_some(0.1),
        }
    }

    fn close(got: &[f32], want: &[f32], what: &str) {
        assert_close(got, want, 2e-6, 1e-4, what);
    }

    fn check(kind: PolicyKind, actions: Vec<f32>, policy: Vec<f32>, log_std: Vec<f32>) {
        let value = vec![0.5f32, -1.0, 2.0, 0.0, 1.5, -0.5, 3.0, 0.25];
        let returns = vec![1.0f32, -0.5, 1.0, 0.5, 1.5, -2.0, 2.0, 0.0];
        let advantages = vec![1.2f32, -0.7, 0.4, -1.5, 0.9, 2.0, -0.3, -1.1];
        let sigma_logit = vec![-2.0f32, -0.3, 0.0, 0.4, 1.1, 2.5, -1.0, 0.8];
        // Old log-probabilities chosen so that the ratios run from 0.5 to 1.6: both clip sides,
        // with advantages of both signs, and the inside of the range.
        let target_ratios = [0.5f64, 0.7, 0.85, 0.95, 1.05, 1.15, 1.35, 1.6];
        let out = Outputs {
            policy,
            value,
            sigma_logit: Some(sigma_logit),
            log_std,
        };
        let head_dim = kind.head_dim();
        let width = kind.action_width();
        let old_log_probs = (0..N)
            .map(|i| {
                let row = &out.policy[i * head_dim..(i + 1) * head_dim];
                let action = &actions[i * width..(i + 1) * width];
                let (log_prob, _) = log_prob_and_entropy(&kind, row, action, &out.log_std);
                (log_prob - target_ratios[i].ln()) as f32
            })
            .collect();
        let batch = MinibatchData {
            actions,
            old_log_probs,
            advantages,
            returns,
        };
        for adaptive in [false, true] {
            let w = weights(adaptive);
            let ours = loss_gradient(&kind, &out, &batch, 1.7, &w);
            let oracle = reference_loss(&kind, &out, &batch, 1.7, &w, &autodiff_device());
            close(&ours.policy, &oracle.policy, "dL/d policy head");
            close(&ours.value, &oracle.value, "dL/dV");
            close(
                ours.sigma_logit.as_ref().unwrap(),
                oracle.sigma_logit.as_ref().unwrap(),
                "dL/dz",
            );
            match (&ours.log_std, &oracle.log_std) {
                (Some(a), Some(b)) => close(a, b, "dL/d log std"),
                (None, None) => {}
                other => panic!("log-std gradient presence differs: {other:?}"),
            }
            let s = &ours.stats;
            let total = s.policy_loss + w.vf_coef * (s.value_loss + s.uncertainty_loss.unwrap())
                - w.ent_coef * s.entropy;
            close(
                &[s.policy_loss as f32],
                &[oracle.policy_loss],
                "policy loss",
            );
            close(&[s.value_loss as f32], &[oracle.value_loss], "value loss");
            close(
                &[s.uncertainty_loss.unwrap() as f32],
                &[oracle.uncertainty_loss.unwrap()],
                "uncertainty loss",
            );
            close(&[s.entropy as f32], &[oracle.entropy], "entropy");
            // With beta the bonus is mean(beta H), not a product of means.
            if !adaptive {
                close(&[total as f32], &[oracle.total], "total loss");
            }
            assert_eq!(
                s.clip_fraction,
                4.0 / 8.0,
                "ratios 0.5, 0.7, 1.35, 1.6 are outside"
            );
        }
    }

    #[test]
    fn a_non_finite_statistic_is_named() {
        let finite = UpdateStats {
            policy_loss: 0.1,
            value_loss: 2.0,
            uncertainty_loss: Some(0.5),
            entropy: 0.6,
            beta_mean: None,
            clip_fraction: 0.1,
            approx_kl: 0.01,
        };
        assert_eq!(finite.non_finite(), None);
        let nan_value = UpdateStats {
            value_loss: f64::NAN,
            ..finite.clone()
        };
        assert_eq!(nan_value.non_finite(), Some("value loss"));
        let inf_head = UpdateStats {
            uncertainty_loss: Some(f64::INFINITY),
            ..finite
        };
        assert_eq!(inf_head.non_finite(), Some("uncertainty loss"));
    }

    #[test]
    fn categorical_gradient_matches_autodiff() {
        let policy: Vec<f32> = (0..N * 3)
            .map(|i| ((i * 7 % 11) as f32 - 5.0) * 0.4)
            .collect();
        let actions = vec![0.0, 1.0, 2.0, 1.0, 0.0, 2.0, 2.0, 1.0];
        check(
            PolicyKind::Categorical { n: 3 },
            actions,
            policy,
            Vec::new(),
        );
    }

    #[test]
    fn gaussian_gradient_matches_autodiff() {
        let policy: Vec<f32> = (0..N * 2)
            .map(|i| ((i * 5 % 9) as f32 - 4.0) * 0.3)
            .collect();
        let actions: Vec<f32> = (0..N * 2)
            .map(|i| ((i * 3 % 7) as f32 - 3.0) * 0.5)
            .collect();
        let kind = PolicyKind::Gaussian {
            dim: 2,
            low: vec![-2.0; 2],
            high: vec![2.0; 2],
        };
        check(kind, actions, policy, vec![-0.3, 0.4]);
    }
}
