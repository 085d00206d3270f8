//! The networks: Stable-Baselines3's `MlpPolicy` actor-critic (separate 2 x 64 tanh MLPs,
//! orthogonal init) plus CP-PPO's uncertainty head (paper 4.2), and the action distributions.
//!
//! Weights are initialised here from the run's own seeded RNG rather than burn's initialisers:
//! burn's seed is global to a backend, which two workers training at once would share.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::config::TrainConfig;
use super::tanh::tanh_in_place;
use crate::env::{Action, EnvDescription, Space};

/// ln(2 pi) / 2, the constant of the Gaussian log-density.
pub const HALF_LN_2PI: f32 = 0.918_938_5;

/// What the policy head outputs: the action distribution family and its size.
#[derive(Debug, Clone, PartialEq)]
pub enum PolicyKind {
    /// Categorical over `n` actions (the head outputs logits).
    Categorical { n: usize },
    /// Diagonal Gaussian over `dim` actions with a state-independent log-std (SB3's
    /// `DiagGaussianDistribution`); samples are clipped to `[low, high]` before the env sees them.
    Gaussian {
        dim: usize,
        low: Vec<f32>,
        high: Vec<f32>,
    },
}

impl PolicyKind {
    pub fn from_space(space: &Space) -> PolicyKind {
        match space {
            Space::Discrete { n } => PolicyKind::Categorical { n: *n },
            Space::Box { low, high } => PolicyKind::Gaussian {
                dim: low.len(),
                low: low.clone(),
                high: high.clone(),
            },
        }
    }

    /// Width of the policy head's output.
    pub fn head_dim(&self) -> usize {
        match self {
            PolicyKind::Categorical { n } => *n,
            PolicyKind::Gaussian { dim, .. } => *dim,
        }
    }

    /// Floats stored per action in a rollout (an index is stored as one float).
    pub fn action_width(&self) -> usize {
        match self {
            PolicyKind::Categorical { .. } => 1,
            PolicyKind::Gaussian { dim, .. } => *dim,
        }
    }
}

/// Shapes of the networks of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    pub obs_dim: usize,
    pub hidden: usize,
    pub policy: PolicyKind,
    pub uncertainty_head: bool,
}

impl ModelSpec {
    /// The networks a run of `config` trains on `env` (one of its kind: only its spaces are
    /// read).
    pub fn of(config: &TrainConfig, env: &EnvDescription) -> ModelSpec {
        ModelSpec {
            obs_dim: env.observation_space.dim(),
            hidden: config.hidden_dim,
            policy: PolicyKind::from_space(&env.action_space),
            uncertainty_head: config.uncertainty_head,
        }
    }

    /// Floats in the networks [`ActorCritic::new`] builds from this spec.
    pub fn parameter_count(&self) -> usize {
        let (h, head) = (self.hidden, self.policy.head_dim());
        let linear = |i: usize, o: usize| i * o + o;
        let trunk = linear(self.obs_dim, h) + linear(h, h);
        let log_std = match self.policy {
            PolicyKind::Gaussian { dim, .. } => dim,
            PolicyKind::Categorical { .. } => 0,
        };
        let uncertainty = if self.uncertainty_head {
            linear(h, h) + linear(h, 1)
        } else {
            0
        };
        2 * trunk + linear(h, head) + linear(h, 1) + uncertainty + log_std
    }
}

/// Two tanh hidden layers: the body of SB3's actor and of its critic.
#[derive(Module, Debug)]
pub struct Trunk {
    hidden1: Linear,
    hidden2: Linear,
}

impl Trunk {
    fn forward(&self, obs: Tensor<2>) -> Tensor<2> {
        tanh_reusing_output(
            self.hidden2
                .forward(tanh_reusing_output(self.hidden1.forward(obs))),
        )
    }
}

/// tanh on the host by [`super::tanh`] (libm's scalar tanh, which the backends call, was the
/// largest single cost of training), with a backward that reuses the output: gradient exactly
/// `1 - t^2`. The backends here are CPU ones, so the round trip is memory copies.
/// In a tracked graph the value is built as `x * slope + (t - x * slope)`, with the slope and
/// the offset constants: two ops, whose gradient is exactly the slope and whose value is `t`
/// to within an ulp of its larger part.
fn tanh_reusing_output(x: Tensor<2>) -> Tensor<2> {
    let dims = x.dims();
    let device = x.device();
    let input = to_host(x.clone());
    let mut t = input.clone();
    tanh_in_place(&mut t);
    let on_device =
        |values: Vec<f32>| Tensor::<2>::from_data(TensorData::new(values, dims), &device);
    if !x.is_tracked() {
        return on_device(t);
    }
    let slope: Vec<f32> = t.iter().map(|t| 1.0 - t * t).collect();
    let offset: Vec<f32> = t
        .iter()
        .zip(&input)
        .zip(&slope)
        .map(|((t, x), s)| t - x * s)
        .collect();
    x.mul(on_device(slope)).add(on_device(offset))
}

/// sigma(s): Linear + ReLU, Linear, softplus, on the critic's last hidden features (paper 4.2).
/// The network stops before the softplus: the loss's gradient through it is written on the
/// host (see `ppo`), and every reader of sigma is on the host, so the softplus is applied there
/// ([`softplus`]) rather than as four more tensor ops per minibatch.
#[derive(Module, Debug)]
pub struct UncertaintyHead {
    hidden: Linear,
    out: Linear,
}

impl UncertaintyHead {
    fn forward(&self, features: Tensor<2>) -> Tensor<2> {
        self.out.forward(relu(self.hidden.forward(features)))
    }
}

/// softplus(z) = ln(1 + e^z), written to neither overflow nor lose small values.
pub fn softplus(z: f32) -> f32 {
    z.max(0.0) + (-z.abs()).exp().ln_1p()
}

/// d softplus / dz.
pub fn sigmoid(z: f32) -> f32 {
    1.0 / (1.0 + (-z).exp())
}

/// Actor, critic and (for CP-PPO) the uncertainty head.
#[derive(Module, Debug)]
pub struct ActorCritic {
    actor: Trunk,
    action_head: Linear,
    critic: Trunk,
    value_head: Linear,
    uncertainty: Option<UncertaintyHead>,
    log_std: Option<Param<Tensor<1>>>,
}

/// The three heads evaluated on a batch of observations.
pub struct Heads {
    /// Logits (categorical) or means (Gaussian), [batch, head_dim].
    pub policy: Tensor<2>,
    /// V(s), [batch, 1].
    pub value: Tensor<2>,
    /// The uncertainty head's output before its softplus, [batch, 1], when the run has one:
    /// sigma(s) = softplus(sigma_logit).
    pub sigma_logit: Option<Tensor<2>>,
}

impl ActorCritic {
    /// SB3's initialisation: orthogonal weights with gain sqrt(2) on hidden layers, 0.01 on the
    /// policy output and 1.0 on the value output, zero biases, log-std 0. The uncertainty head
    /// has no SB3 counterpart; it is initialised like the critic (sqrt(2) hidden, 1.0 output).
    pub fn new(spec: &ModelSpec, rng: &mut ChaCha8Rng, device: &Device) -> ActorCritic {
        let hidden_gain = std::f32::consts::SQRT_2;
        let h = spec.hidden;
        let trunk = |rng: &mut ChaCha8Rng| Trunk {
            hidden1: orthogonal_linear(spec.obs_dim, h, hidden_gain, rng, device),
            hidden2: orthogonal_linear(h, h, hidden_gain, rng, device),
        };
        let actor = trunk(rng);
        let critic = trunk(rng);
        let action_head = orthogonal_linear(h, spec.policy.head_dim(), 0.01, rng, device);
        let value_head = orthogonal_linear(h, 1, 1.0, rng, device);
        let uncertainty = spec.uncertainty_head.then(|| UncertaintyHead {
            hidden: orthogonal_linear(h, h, hidden_gain, rng, device),
            out: orthogonal_linear(h, 1, 1.0, rng, device),
        });
        let log_std = match &spec.policy {
            PolicyKind::Gaussian { dim, .. } => {
                Some(Param::from_tensor(Tensor::zeros([*dim], device)))
            }
            PolicyKind::Categorical { .. } => None,
        };
        ActorCritic {
            actor,
            action_head,
            critic,
            value_head,
            uncertainty,
            log_std,
        }
    }

    /// Evaluates all heads on `obs` [batch, obs_dim]. With `detach_uncertainty` the uncertainty
    /// head reads the critic's features outside the graph: L_UNC then trains the head alone,
    /// not the critic's trunk (an ablation; the paper's head shares the trunk).
    pub fn forward(&self, obs: Tensor<2>, detach_uncertainty: bool) -> Heads {
        let (value, sigma_logit) = self.critic(obs.clone(), detach_uncertainty);
        Heads {
            policy: self.policy(obs),
            value,
            sigma_logit,
        }
    }

    /// The policy head alone (logits or means), in the graph: the update's view of the actor.
    fn policy(&self, obs: Tensor<2>) -> Tensor<2> {
        self.action_head.forward(self.actor.forward(obs))
    }

    /// A copy of the actor on the host, for acting (rollouts, evaluation, prediction).
    pub fn host_actor(&self) -> HostActor {
        HostActor {
            layers: [
                HostLinear::from(&self.actor.hidden1),
                HostLinear::from(&self.actor.hidden2),
                HostLinear::from(&self.action_head),
            ],
            log_std: self.log_std().map(to_host).unwrap_or_default(),
        }
    }

    /// The critic and the uncertainty head on the host, for /predict's few rows a request.
    pub fn host_critic(&self) -> HostCritic {
        HostCritic {
            trunk: [
                HostLinear::from(&self.critic.hidden1),
                HostLinear::from(&self.critic.hidden2),
            ],
            value: HostLinear::from(&self.value_head),
            uncertainty: self
                .uncertainty
                .as_ref()
                .map(|u| [HostLinear::from(&u.hidden), HostLinear::from(&u.out)]),
        }
    }

    /// V(s) and the uncertainty head's pre-softplus output (when the run has the head).
    fn critic(&self, obs: Tensor<2>, detach_uncertainty: bool) -> (Tensor<2>, Option<Tensor<2>>) {
        let features = self.critic.forward(obs);
        let sigma_logit = self.uncertainty.as_ref().map(|u| {
            let input = features.clone();
            u.forward(if detach_uncertainty {
                input.detach()
            } else {
                input
            })
        });
        (self.value_head.forward(features), sigma_logit)
    }

    /// V(s) and sigma(s) of every row of `obs`, on the host.
    pub fn critic_host(&self, obs: Tensor<2>) -> (Vec<f32>, Option<Vec<f32>>) {
        let (value, sigma_logit) = self.critic(obs, false);
        let sigma = sigma_logit.map(|z| to_host(z).into_iter().map(softplus).collect());
        (to_host(value), sigma)
    }

    /// The Gaussian policy's log-std, [dim] (None for a categorical policy).
    pub fn log_std(&self) -> Option<Tensor<1>> {
        self.log_std.as_ref().map(|p| p.val())
    }
}

/// The actor on the host. Acting is one forward of a few rows per env step: through burn that
/// is a dozen tensor ops whose fixed cost dwarfs the ~5k multiply-adds, so rollouts and
/// evaluations run this plain loop instead (the update keeps the graph).
pub struct HostActor {
    layers: [HostLinear; 3],
    /// The Gaussian policy's log-std (empty for a categorical policy).
    pub log_std: Vec<f32>,
}

impl HostActor {
    /// Whether every weight is a finite number (a diverged update leaves NaN behind).
    pub fn is_finite(&self) -> bool {
        self.layers
            .iter()
            .flat_map(|l| l.weight.iter().chain(&l.bias))
            .chain(&self.log_std)
            .all(|w| w.is_finite())
    }

    /// Logits (categorical) or means (Gaussian) for `rows` observations, row-major.
    pub fn policy(&self, obs: &[f32], rows: usize) -> Vec<f32> {
        let [hidden1, hidden2, head] = &self.layers;
        let mut h = hidden1.forward(obs, rows);
        tanh_in_place(&mut h);
        let mut h = hidden2.forward(&h, rows);
        tanh_in_place(&mut h);
        head.forward(&h, rows)
    }
}

/// The critic on the host: as [`HostActor`], a request of a few rows through burn would pay a
/// dozen tensor ops' fixed cost for ~10k multiply-adds. Same layers, same order of the
/// multiply-adds within a row as [`HostLinear::forward`]; it agrees with
/// [`ActorCritic::critic_host`] to float rounding (burn's matmul sums in another order).
pub struct HostCritic {
    trunk: [HostLinear; 2],
    value: HostLinear,
    uncertainty: Option<[HostLinear; 2]>,
}

impl HostCritic {
    /// V(s) and sigma(s) (None without an uncertainty head) of `rows` observations.
    pub fn values(&self, obs: &[f32], rows: usize) -> (Vec<f32>, Option<Vec<f32>>) {
        let [hidden1, hidden2] = &self.trunk;
        let mut features = hidden1.forward(obs, rows);
        tanh_in_place(&mut features);
        let mut features = hidden2.forward(&features, rows);
        tanh_in_place(&mut features);
        let sigma = self.uncertainty.as_ref().map(|[hidden, out]| {
            let mut h = hidden.forward(&features, rows);
            h.iter_mut().for_each(|v| *v = v.max(0.0));
            out.forward(&h, rows).into_iter().map(softplus).collect()
        });
        (self.value.forward(&features, rows), sigma)
    }
}

/// A Linear layer's weight ([in, out], row-major, as burn stores it) and bias.
struct HostLinear {
    weight: Vec<f32>,
    bias: Vec<f32>,
}

impl From<&Linear> for HostLinear {
    fn from(linear: &Linear) -> HostLinear {
        HostLinear {
            weight: to_host(linear.weight.val()),
            bias: to_host(linear.bias.as_ref().expect("layers have biases").val()),
        }
    }
}

impl HostLinear {
    /// `x W + b` for `rows` rows of `x`. Every output is summed in one order whatever the
    /// blocking: the bias, then `x_i w_i` for i = 0, 1, ... (so a row's outputs do not depend
    /// on the other rows of its batch, and the blocked and the plain loops agree bit for bit).
    /// Blocks of a few rows x a few outputs keep their sums in registers over the whole
    /// input, so each weight is loaded once per block and no sum goes back to memory before it
    /// is done. A row left over (a single state's forward, /predict's) takes a wide block of
    /// outputs at once: its sums are independent chains, so the adds do not wait on each
    /// other's latency.
    fn forward(&self, x: &[f32], rows: usize) -> Vec<f32> {
        if rows < BLOCK_ROWS {
            affine_few(&self.weight, &self.bias, x, rows)
        } else {
            affine(&self.weight, &self.bias, x, rows)
        }
    }
}

/// [`HostLinear::forward`]'s sums, compiled again for AVX2 and for AVX-512 and chosen at run
/// time by what the CPU has: the same adds and multiplies in the same order, four, eight or
/// sixteen lanes at once (no fused multiply-add, so the outputs are bit-identical on every
/// CPU). Each build's blocks hold as many sums as its registers do: 32 by default (eight SSE
/// registers, four AVX ones), 64 with AVX-512 (four of its registers: four chains of adds, as
/// many as its adders keep busy).
#[multiversion::multiversion(targets("x86_64+avx2+avx512f", "x86_64+avx2"))]
fn affine(weight: &[f32], bias: &[f32], x: &[f32], rows: usize) -> Vec<f32> {
    if multiversion::target::selected_target!().supports_feature_str("avx512f") {
        affine_blocked::<16, 64>(weight, bias, x, rows)
    } else {
        affine_blocked::<8, 32>(weight, bias, x, rows)
    }
}

/// [`affine`] for fewer rows than a block's (/predict's single states): AVX-512 is left out,
/// because a 16-lane forward of one state took more of a request's server CPU than the 8-lane
/// one (4-5% in interleaved runs, `benches/predict_load.sh`'s setup), where a batch's forward
/// (a certification's) took half the time.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn affine_few(weight: &[f32], bias: &[f32], x: &[f32], rows: usize) -> Vec<f32> {
    affine_blocked::<8, 32>(weight, bias, x, rows)
}

/// [`affine`] in blocks of [`BLOCK_ROWS`] rows x `BLOCK` outputs, and `WIDE` outputs of a row
/// left over.
#[inline(always)]
fn affine_blocked<const BLOCK: usize, const WIDE: usize>(
    weight: &[f32],
    bias: &[f32],
    x: &[f32],
    rows: usize,
) -> Vec<f32> {
    let d_out = bias.len();
    let mut out = vec![0.0; rows * d_out];
    let blocked_rows = rows - rows % BLOCK_ROWS;
    let blocked_outputs = d_out - d_out % BLOCK;
    for o in (0..blocked_outputs).step_by(BLOCK) {
        for r in (0..blocked_rows).step_by(BLOCK_ROWS) {
            block::<BLOCK_ROWS, BLOCK>(weight, bias, x, &mut out, r, o);
        }
    }
    let wide_outputs = d_out - d_out % WIDE;
    for r in blocked_rows..rows {
        for o in (0..wide_outputs).step_by(WIDE) {
            block::<1, WIDE>(weight, bias, x, &mut out, r, o);
        }
        for o in (wide_outputs..blocked_outputs).step_by(BLOCK) {
            block::<1, BLOCK>(weight, bias, x, &mut out, r, o);
        }
    }
    // The outputs past the last whole block (a policy's or a value's head: 1 to 15 of them),
    // row by row, with their sums in registers too: summed in memory, each add waited on the
    // store before it, and these few hundred multiply-adds took a quarter of a forward.
    for r in 0..rows {
        let mut o = blocked_outputs;
        if d_out - o >= 8 {
            block::<1, 8>(weight, bias, x, &mut out, r, o);
            o += 8;
        }
        match d_out - o {
            0 => {}
            1 => block::<1, 1>(weight, bias, x, &mut out, r, o),
            2 => block::<1, 2>(weight, bias, x, &mut out, r, o),
            3 => block::<1, 3>(weight, bias, x, &mut out, r, o),
            4 => block::<1, 4>(weight, bias, x, &mut out, r, o),
            5 => block::<1, 5>(weight, bias, x, &mut out, r, o),
            6 => block::<1, 6>(weight, bias, x, &mut out, r, o),
            7 => block::<1, 7>(weight, bias, x, &mut out, r, o),
            _ => unreachable!("fewer outputs than a block's are left"),
        }
    }
    out
}

/// Rows of a block of [`affine`].
const BLOCK_ROWS: usize = 4;

/// Outputs `o..o + O` of rows `r..r + R` of [`affine`].
#[inline(always)]
fn block<const R: usize, const O: usize>(
    weight: &[f32],
    bias: &[f32],
    x: &[f32],
    out: &mut [f32],
    r: usize,
    o: usize,
) {
    let d_out = bias.len();
    let d_in = weight.len() / d_out;
    let bias: [f32; O] = bias[o..o + O].try_into().unwrap();
    let mut acc = [bias; R];
    for i in 0..d_in {
        let start = i * d_out + o;
        let w: &[f32; O] = weight[start..start + O].try_into().unwrap();
        for (k, sums) in acc.iter_mut().enumerate() {
            let xi = x[(r + k) * d_in + i];
            for (a, &wj) in sums.iter_mut().zip(w) {
                *a += xi * wj;
            }
        }
    }
    for (k, sums) in acc.iter().enumerate() {
        let start = (r + k) * d_out + o;
        out[start..start + O].copy_from_slice(sums);
    }
}

/// A float tensor's values, row-major, on the host.
pub fn to_host<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .try_into_vec::<f32>()
        .expect("the networks are f32")
}

/// A Linear layer with torch's `orthogonal_` init of its [out, in] weight (burn stores it as
/// [in, out]) and a zero bias.
fn orthogonal_linear(
    d_in: usize,
    d_out: usize,
    gain: f32,
    rng: &mut ChaCha8Rng,
    device: &Device,
) -> Linear {
    let w_out_in = orthogonal(d_out, d_in, gain, rng);
    let mut w_in_out = vec![0.0f32; d_in * d_out];
    for o in 0..d_out {
        for i in 0..d_in {
            w_in_out[i * d_out + o] = w_out_in[o * d_in + i];
        }
    }
    Linear {
        weight: Param::from_tensor(Tensor::from_data(
            TensorData::new(w_in_out, [d_in, d_out]),
            device,
        )),
        bias: Some(Param::from_tensor(Tensor::zeros([d_out], device))),
    }
}

/// A `rows x cols` matrix (row-major) with orthonormal rows or columns, whichever are fewer,
/// times `gain`: torch's `nn.init.orthogonal_` (QR of a Gaussian matrix with the signs of R's
/// diagonal folded into Q). Gram-Schmidt yields R with a positive diagonal, which is exactly
/// that sign convention.
pub fn orthogonal(rows: usize, cols: usize, gain: f32, rng: &mut ChaCha8Rng) -> Vec<f32> {
    // Orthonormalise the columns of a tall m x n matrix (m >= n), then transpose back if needed.
    let (m, n) = if rows >= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    let mut q: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..m).map(|_| StandardNormal.sample(rng)).collect())
        .collect();
    for j in 0..n {
        let (done, rest) = q.split_at_mut(j);
        let column = &mut rest[0];
        for earlier in done.iter() {
            let dot: f64 = column.iter().zip(earlier).map(|(a, b)| a * b).sum();
            for (a, b) in column.iter_mut().zip(earlier) {
                *a -= dot * b;
            }
        }
        let norm = column.iter().map(|x| x * x).sum::<f64>().sqrt();
        column.iter_mut().for_each(|x| *x /= norm);
    }
    let mut out = vec![0.0f32; rows * cols];
    for (j, column) in q.iter().enumerate() {
        for (i, &x) in column.iter().enumerate() {
            // Column j of the tall matrix is column j of the result, or row j when transposed.
            let (r, c) = if rows >= cols { (i, j) } else { (j, i) };
            out[r * cols + c] = gain * x as f32;
        }
    }
    out
}

/// An action drawn by the behaviour policy on the host, with its log-probability.
pub struct SampledAction {
    /// What the rollout stores and the loss re-evaluates (unclipped for a Gaussian, as SB3).
    pub stored: Vec<f32>,
    /// What the env receives (clipped to the bounds for a Gaussian).
    pub env_action: Vec<f32>,
    pub log_prob: f32,
}

/// Samples (or, `deterministic`, takes argmax / the mean) from one row of policy-head output.
/// Done on the host with the run's RNG, so that sampling is seeded per run and costs no tensor op.
pub fn sample_action(
    policy: &PolicyKind,
    head_row: &[f32],
    log_std: &[f32],
    deterministic: bool,
    rng: &mut ChaCha8Rng,
) -> SampledAction {
    match policy {
        PolicyKind::Categorical { .. } => {
            let log_z = log_normalizer(head_row);
            let index = if deterministic {
                argmax(head_row)
            } else {
                let u: f32 = rng.random();
                let mut cumulative = 0.0f32;
                let mut chosen = head_row.len() - 1;
                for (i, l) in head_row.iter().enumerate() {
                    cumulative += (l - log_z).exp();
                    if u < cumulative {
                        chosen = i;
                        break;
                    }
                }
                chosen
            };
            SampledAction {
                stored: vec![index as f32],
                env_action: vec![index as f32],
                log_prob: head_row[index] - log_z,
            }
        }
        PolicyKind::Gaussian { low, high, .. } => {
            let mut stored = Vec::with_capacity(head_row.len());
            let mut log_prob = 0.0f32;
            for (&mean, &ls) in head_row.iter().zip(log_std) {
                let z: f32 = if deterministic {
                    0.0
                } else {
                    StandardNormal.sample(rng)
                };
                stored.push(mean + ls.exp() * z);
                log_prob += -0.5 * z * z - ls - HALF_LN_2PI;
            }
            let env_action = clip_action(&stored, low, high);
            SampledAction {
                stored,
                env_action,
                log_prob,
            }
        }
    }
}

/// A Gaussian action clipped to the action bounds, as the env receives it (SB3's `np.clip`).
pub fn clip_action(action: &[f32], low: &[f32], high: &[f32]) -> Vec<f32> {
    action
        .iter()
        .zip(low.iter().zip(high))
        .map(|(&a, (&lo, &hi))| a.clamp(lo, hi))
        .collect()
}

/// What the env receives for a sampled action's `env_action` values: an index for a categorical
/// policy, the (clipped) vector for a Gaussian one.
pub fn env_action<'a>(policy: &PolicyKind, values: &'a [f32]) -> Action<'a> {
    match policy {
        PolicyKind::Categorical { .. } => Action::Discrete(values[0] as usize),
        PolicyKind::Gaussian { .. } => Action::Continuous(values),
    }
}

/// ln(sum(exp(logits))), the categorical's log-normalizer, without overflow.
pub fn log_normalizer(logits: &[f32]) -> f32 {
    let max = logits.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
    max + logits.iter().map(|l| (l - max).exp()).sum::<f32>().ln()
}

pub(super) fn argmax(xs: &[f32]) -> usize {
    xs.iter()
        .enumerate()
        .fold((0, f32::NEG_INFINITY), |best, (i, &x)| {
            if x > best.1 { (i, x) } else { best }
        })
        .0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    use crate::agent::test_support::assert_close;

    #[test]
    fn the_host_critic_agrees_with_the_networks_to_float_rounding() {
        let device = burn::tensor::Device::flex();
        for uncertainty_head in [true, false] {
            let spec = ModelSpec {
                obs_dim: 5,
                hidden: 64,
                policy: PolicyKind::Categorical { n: 3 },
                uncertainty_head,
            };
            let model = ActorCritic::new(&spec, &mut ChaCha8Rng::seed_from_u64(4), &device);
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let rows = 37;
            let obs: Vec<f32> = (0..rows * 5).map(|_| rng.random_range(-3.0..3.0)).collect();
            let (values, sigmas) = model.critic_host(Tensor::from_data(
                burn::tensor::TensorData::new(obs.clone(), [rows, 5]),
                &device,
            ));
            let (host_values, host_sigmas) = model.host_critic().values(&obs, rows);
            assert_close(&host_values, &values, 1e-6, 1e-5, "V(s)");
            assert_eq!(host_sigmas.is_some(), uncertainty_head);
            if let (Some(host), Some(burn)) = (host_sigmas, sigmas) {
                assert_close(&host, &burn, 1e-6, 1e-5, "sigma(s)");
            }
        }
    }

    /// The blocks change where the sums are kept, not their order: every shape, blocked or in
    /// the leftover rows and outputs (1 to 15 of them), gives the plain row-by-row sum bit for
    /// bit, in both blockings; the layer itself runs the builds this CPU has (AVX2 for a few
    /// rows, AVX-512 for more where it has it), so this also checks them against the plain
    /// loop of the default build.
    #[test]
    fn a_blocked_layer_sums_every_output_as_the_plain_loop_does() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for (d_in, d_out, rows) in [
            (4, 64, 16),
            (64, 2, 5),
            (7, 19, 9),
            (64, 64, 1),
            (3, 8, 4),
            (5, 45, 7),
            (64, 256, 1),
            (9, 1, 6),
            (6, 14, 2),
            (3, 15, 5),
            (64, 64, 6),
            (11, 24, 4),
            (64, 130, 3),
        ] {
            let mut values =
                |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-2.0..2.0)).collect() };
            let layer = HostLinear {
                weight: values(d_in * d_out),
                bias: values(d_out),
            };
            let x = values(rows * d_in);
            let plain: Vec<f32> = x
                .chunks_exact(d_in)
                .flat_map(|row| {
                    let mut acc = layer.bias.clone();
                    for (&xi, w) in row.iter().zip(layer.weight.chunks_exact(d_out)) {
                        for (a, &wi) in acc.iter_mut().zip(w) {
                            *a += xi * wi;
                        }
                    }
                    acc
                })
                .collect();
            let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            let (w, b) = (&layer.weight, &layer.bias);
            for (blocking, blocked) in [
                ("this CPU's", layer.forward(&x, rows)),
                ("8-wide", affine_blocked::<8, 32>(w, b, &x, rows)),
                ("16-wide", affine_blocked::<16, 64>(w, b, &x, rows)),
            ] {
                assert_eq!(
                    bits(&blocked),
                    bits(&plain),
                    "{blocking} blocks, {d_in}x{d_out}, {rows} rows"
                );
            }
        }
    }

    /// The ablation's point: with the head detached, L_UNC's gradient reaches the head's own
    /// weights and stops there.
    #[test]
    fn a_detached_uncertainty_head_sends_no_gradient_into_the_critic() {
        let device = crate::agent::test_support::autodiff_device();
        let spec = ModelSpec {
            obs_dim: 3,
            hidden: 8,
            policy: PolicyKind::Categorical { n: 2 },
            uncertainty_head: true,
        };
        let model = ActorCritic::new(&spec, &mut ChaCha8Rng::seed_from_u64(1), &device);
        let obs: Tensor<2> = Tensor::from_data(
            burn::tensor::TensorData::new(vec![0.1f32, -0.2, 0.3, 0.5, 0.0, -0.4], [2, 3]),
            &device,
        );
        let moved =
            |grad: Option<Tensor<2>>| grad.is_some_and(|g| to_host(g).iter().any(|v| *v != 0.0));
        for detach in [false, true] {
            let heads = model.forward(obs.clone(), detach);
            let grads = heads.sigma_logit.expect("the head").sum().backward();
            let head = model
                .uncertainty
                .as_ref()
                .expect("the head")
                .out
                .weight
                .val();
            assert!(moved(head.grad(&grads)), "detach {detach}: the head learns");
            let trunk = model.critic.hidden1.weight.val().grad(&grads);
            assert_eq!(moved(trunk), !detach, "detach {detach}: the critic's trunk");
        }
    }

    #[test]
    fn the_parameter_count_is_what_burn_counts() {
        let device = crate::agent::test_support::autodiff_device();
        let gaussian = PolicyKind::Gaussian {
            dim: 4,
            low: vec![-1.0; 4],
            high: vec![1.0; 4],
        };
        for (policy, uncertainty_head) in [
            (PolicyKind::Categorical { n: 3 }, true),
            (PolicyKind::Categorical { n: 2 }, false),
            (gaussian, true),
        ] {
            let spec = ModelSpec {
                obs_dim: 6,
                hidden: 16,
                policy,
                uncertainty_head,
            };
            let model = ActorCritic::new(&spec, &mut ChaCha8Rng::seed_from_u64(0), &device);
            assert_eq!(spec.parameter_count(), model.num_params(), "{spec:?}");
        }
    }

    #[test]
    fn orthogonal_rows_or_columns_are_orthonormal_times_gain() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for (rows, cols) in [(64, 4), (2, 64), (64, 64)] {
            let w = orthogonal(rows, cols, 2.0, &mut rng);
            let (short, long, by_row) = if rows <= cols {
                (rows, cols, true)
            } else {
                (cols, rows, false)
            };
            let at = |a: usize, k: usize| if by_row { w[a * cols + k] } else { w[k * cols + a] } as f64;
            for a in 0..short {
                for b in 0..short {
                    let dot: f64 = (0..long).map(|k| at(a, k) * at(b, k)).sum();
                    let expected = if a == b { 4.0 } else { 0.0 };
                    assert!(
                        (dot - expected).abs() < 1e-4,
                        "{rows}x{cols} ({a},{b}): {dot}"
                    );
                }
            }
        }
    }

    /// The host actor is the graph's actor: same weights, same function, to float rounding.
    #[test]
    fn host_actor_matches_the_graph_forward() {
        let device = crate::agent::device::device_for(crate::agent::config::BackendKind::Flex)
            .expect("flex");
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for policy in [
            PolicyKind::Categorical { n: 3 },
            PolicyKind::Gaussian {
                dim: 2,
                low: vec![-1.0; 2],
                high: vec![1.0; 2],
            },
        ] {
            let spec = ModelSpec {
                obs_dim: 5,
                hidden: 64,
                policy,
                uncertainty_head: false,
            };
            let model = ActorCritic::new(&spec, &mut rng, &device);
            let rows = 7;
            // Inputs up to +-7.7, so that the activations reach tanh's curved and saturated ranges.
            let obs: Vec<f32> = (0..rows * 5)
                .map(|i| ((i * 37 % 23) as f32 - 11.0) * 0.7)
                .collect();
            let graph = to_host(model.policy(Tensor::from_data(
                TensorData::new(obs.clone(), [rows, 5]),
                &device,
            )));
            let host = model.host_actor().policy(&obs, rows);
            assert_close(&host, &graph, 1e-5, 1e-5, "policy head");
        }
    }

    #[test]
    fn categorical_sampling_follows_the_softmax() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let policy = PolicyKind::Categorical { n: 3 };
        let logits = [0.0f32, (2.0f32).ln(), (3.0f32).ln()]; // probabilities 1/6, 2/6, 3/6
        let mut counts = [0usize; 3];
        for _ in 0..60_000 {
            let s = sample_action(&policy, &logits, &[], false, &mut rng);
            counts[s.stored[0] as usize] += 1;
            let p = (s.log_prob as f64).exp();
            assert!((p - (s.stored[0] as f64 + 1.0) / 6.0).abs() < 1e-5);
        }
        for (i, &c) in counts.iter().enumerate() {
            let expected = 60_000.0 * (i as f64 + 1.0) / 6.0;
            assert!(
                (c as f64 - expected).abs() < 5.0 * expected.sqrt(),
                "{counts:?}"
            );
        }
        assert_eq!(
            sample_action(&policy, &logits, &[], true, &mut rng).stored,
            vec![2.0]
        );
    }

    #[test]
    fn gaussian_actions_are_clipped_for_the_env_but_stored_unclipped() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let policy = PolicyKind::Gaussian {
            dim: 1,
            low: vec![-2.0],
            high: vec![2.0],
        };
        let s = sample_action(&policy, &[5.0], &[0.0], true, &mut rng);
        assert_eq!((s.stored[0], s.env_action[0]), (5.0, 2.0));
        assert!(
            (s.log_prob + HALF_LN_2PI).abs() < 1e-6,
            "density at the mean of N(0,1)"
        );
    }
}
