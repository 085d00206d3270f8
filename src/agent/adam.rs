//! Adam as torch computes it, with torch's global gradient-norm clipping (SB3's PPO uses both),
//! applied on the host in one pass over all parameters.
//!
//! Why not burn's optimizer: it issues about 13 tensor ops per parameter tensor (moments, bias
//! correction, the step), and the global-norm clipping burn lacks cost 4 more. The networks here
//! have 12 to 16 tensors of at most 4,160 floats, so those ~200 tiny ops, each with its own
//! allocation and dispatch, were about a third of a whole training run. Read once, the ~20k
//! floats take a few microseconds; the parameters go back as one upload per tensor.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::{Tensor, TensorData};

use super::model::to_host;

const BETA_1: f64 = 0.9;
const BETA_2: f64 = 0.999;
/// Leads the serialised state, so that an optimizer record of another format is refused.
const MAGIC: &[u8; 8] = b"CPADAM01";

/// Adam state: the moments of every parameter tensor, in the module's visiting order.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    epsilon: f32,
    moments: Vec<Moments>,
}

#[derive(Debug, Clone, PartialEq)]
struct Moments {
    step: u64,
    first: Vec<f32>,
    second: Vec<f32>,
}

impl Adam {
    /// SB3's PPO uses torch's Adam with eps 1e-5, no weight decay and no per-tensor clipping.
    pub fn new(epsilon: f32) -> Adam {
        Adam {
            epsilon,
            moments: Vec::new(),
        }
    }

    /// Scales the gradients so that their global L2 norm is at most `max_grad_norm` (torch's
    /// `clip_grad_norm_`; burn's `GradientClipping::Norm` clips each tensor on its own, which is
    /// another update), then takes one Adam step with learning rate `lr`.
    pub fn step<M: Module>(
        &mut self,
        model: M,
        grads: &GradientsParams,
        lr: f64,
        max_grad_norm: f64,
    ) -> M {
        let mut read = ReadGrads {
            grads,
            host: Vec::new(),
        };
        model.visit(&mut read);
        let mut host = read.host;
        let norm = host
            .iter()
            .flatten()
            .flatten()
            .map(|&g| g as f64 * g as f64)
            .sum::<f64>()
            .sqrt();
        // torch: clip_coef = max_norm / (norm + 1e-6), applied when below 1.
        let coef = max_grad_norm / (norm + 1e-6);
        if coef < 1.0 {
            let coef = coef as f32;
            host.iter_mut().flatten().flatten().for_each(|g| *g *= coef);
        }
        if self.moments.len() < host.len() {
            self.moments.resize_with(host.len(), || Moments {
                step: 0,
                first: Vec::new(),
                second: Vec::new(),
            });
        }
        model.map(&mut ApplyAdam {
            adam: self,
            grads: host.into_iter(),
            lr,
            index: 0,
        })
    }

    /// The moments, for a checkpoint: `CPADAM01`, epsilon, the tensor count, then per tensor its
    /// step, length and both moments (little-endian).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&self.epsilon.to_le_bytes());
        out.extend_from_slice(&(self.moments.len() as u64).to_le_bytes());
        for m in &self.moments {
            out.extend_from_slice(&m.step.to_le_bytes());
            out.extend_from_slice(&(m.first.len() as u64).to_le_bytes());
            for x in m.first.iter().chain(&m.second) {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        out
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Adam, String> {
        let mut reader = Reader(bytes.strip_prefix(MAGIC).ok_or_else(|| {
            "not this engine's Adam state (a checkpoint of an older cp-ppo, whose optimizer \
             was burn's, can serve predictions but not resume)"
                .to_string()
        })?);
        let epsilon = f32::from_le_bytes(reader.take()?);
        let count = u64::from_le_bytes(reader.take()?);
        let mut moments = Vec::new();
        for _ in 0..count {
            let step = u64::from_le_bytes(reader.take()?);
            let len = u64::from_le_bytes(reader.take()?) as usize;
            let mut floats = |n: usize| -> Result<Vec<f32>, String> {
                (0..n)
                    .map(|_| reader.take().map(f32::from_le_bytes))
                    .collect()
            };
            let first = floats(len)?;
            let second = floats(len)?;
            moments.push(Moments {
                step,
                first,
                second,
            });
        }
        if !reader.0.is_empty() {
            return Err("trailing bytes after the Adam state".to_string());
        }
        Ok(Adam { epsilon, moments })
    }
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let (head, rest) = self
            .0
            .split_first_chunk::<N>()
            .ok_or_else(|| "truncated Adam state".to_string())?;
        self.0 = rest;
        Ok(*head)
    }
}

/// Every parameter's gradient on the host (None for a parameter the loss did not reach).
struct ReadGrads<'a> {
    grads: &'a GradientsParams,
    host: Vec<Option<Vec<f32>>>,
}

impl ModuleVisitor for ReadGrads<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.host.push(self.grads.get::<D>(param.id).map(to_host));
    }
}

struct ApplyAdam<'a> {
    adam: &'a mut Adam,
    grads: std::vec::IntoIter<Option<Vec<f32>>>,
    lr: f64,
    index: usize,
}

impl ModuleMapper for ApplyAdam<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let grad = self.grads.next().expect("one gradient slot per parameter");
        let moments = &mut self.adam.moments[self.index];
        self.index += 1;
        // torch skips a parameter without gradient, its step count included.
        let Some(grad) = grad else { return param };
        let (lr, epsilon) = (self.lr, self.adam.epsilon);
        param.map(|tensor| {
            let dims = tensor.dims();
            let device = tensor.device();
            let require_grad = tensor.is_require_grad();
            let mut values = to_host(tensor);
            moments.update(&mut values, &grad, lr, epsilon);
            let fresh = Tensor::from_data(TensorData::new(values, dims), &device);
            if require_grad {
                fresh.require_grad()
            } else {
                fresh
            }
        })
    }
}

impl Moments {
    /// torch's single-tensor Adam: m.lerp_(g, 1 - b1); v = b2 v + (1 - b2) g^2;
    /// p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps).
    fn update(&mut self, values: &mut [f32], grad: &[f32], lr: f64, epsilon: f32) {
        if self.first.is_empty() {
            self.first = vec![0.0; values.len()];
            self.second = vec![0.0; values.len()];
        }
        self.step += 1;
        let t = self.step as i32;
        let step_size = (lr / (1.0 - BETA_1.powi(t))) as f32;
        let correction2_sqrt = (1.0 - BETA_2.powi(t)).sqrt() as f32;
        let (w1, b2, w2) = ((1.0 - BETA_1) as f32, BETA_2 as f32, (1.0 - BETA_2) as f32);
        for (((p, &g), m), v) in values
            .iter_mut()
            .zip(grad)
            .zip(&mut self.first)
            .zip(&mut self.second)
        {
            *m = flush_subnormal(*m + w1 * (g - *m));
            *v = flush_subnormal(*v * b2 + w2 * g * g);
            *p -= step_size * *m / (v.sqrt() / correction2_sqrt + epsilon);
        }
    }
}

/// 0 for a subnormal float. A parameter whose gradient stays 0 (a dead ReLU unit of the
/// uncertainty head) has moments that decay geometrically into the subnormal range, where each
/// float op takes a microcode assist ~100 times slower: that made CP-PPO's Adam five times
/// PPO's. A moment below 1.2e-38 moves its parameter by less than lr * 1e-33, far below an ulp
/// of any weight, so flushing it changes no update.
fn flush_subnormal(x: f32) -> f32 {
    if x.abs() < f32::MIN_POSITIVE { 0.0 } else { x }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{Linear, LinearConfig};
    use burn::optim::{AdamConfig, GradientsParams};
    use burn::tensor::Device;

    use crate::agent::test_support::{assert_close, autodiff_device};

    #[derive(Module, Debug)]
    struct Net {
        a: Linear,
        b: Linear,
    }

    fn net(device: &Device) -> Net {
        Net {
            a: LinearConfig::new(3, 5).init(device),
            b: LinearConfig::new(5, 2).init(device),
        }
    }

    fn loss(net: &Net, scale: f32, device: &Device) -> Tensor<1> {
        let x = Tensor::<2>::from_data(
            TensorData::new(vec![0.5f32, -1.0, 2.0, 1.5, 0.25, -0.75], [2, 3]),
            device,
        );
        net.b
            .forward(net.a.forward(x).tanh())
            .mul_scalar(scale)
            .square()
            .sum()
    }

    fn params(net: &Net) -> Vec<f32> {
        [net.a.weight.val(), net.b.weight.val()]
            .into_iter()
            .flat_map(to_host)
            .chain(
                [net.a.bias.as_ref(), net.b.bias.as_ref()]
                    .into_iter()
                    .flat_map(|b| to_host(b.expect("bias").val())),
            )
            .collect()
    }

    /// burn's Adam is the same update written another way (its bias corrections folded into
    /// one factor), so without clipping the two must agree to float rounding.
    #[test]
    fn matches_burns_adam_without_clipping() {
        let device = autodiff_device();
        let start = net(&device);
        let mut ours = start.clone();
        let mut theirs = start;
        let mut adam = Adam::new(1e-5);
        let mut reference = AdamConfig::new().with_epsilon(1e-5).init();
        for _ in 0..20 {
            let grads = GradientsParams::from_grads(loss(&ours, 1.0, &device).backward(), &ours);
            ours = adam.step(ours, &grads, 1e-2, f64::INFINITY);
            let grads =
                GradientsParams::from_grads(loss(&theirs, 1.0, &device).backward(), &theirs);
            theirs = reference.step(1e-2, theirs, grads);
        }
        assert_close(&params(&ours), &params(&theirs), 1e-5, 1e-5, "parameters");
    }

    /// With clipping on, the step is that of the gradients scaled to the norm bound: for the
    /// first step Adam's update is invariant to a common scale (up to epsilon, taken tiny here),
    /// so it must equal the unclipped step, while the first moment carries the clipped norm.
    #[test]
    fn clips_the_global_norm_before_the_moments() {
        let device = autodiff_device();
        let start = net(&device);
        let grads = GradientsParams::from_grads(loss(&start, 100.0, &device).backward(), &start);
        let mut clipped = Adam::new(1e-12);
        let mut free = Adam::new(1e-12);
        let a = clipped.step(start.clone(), &grads, 1e-2, 0.5);
        let b = free.step(start, &grads, 1e-2, f64::INFINITY);
        for (x, y) in params(&a).iter().zip(&params(&b)) {
            assert!((x - y).abs() < 1e-6, "{x} {y}");
        }
        let norm = |adam: &Adam| {
            adam.moments
                .iter()
                .flat_map(|m| &m.first)
                .map(|&m| (m as f64 / (1.0 - BETA_1)).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        assert!((norm(&clipped) - 0.5).abs() < 1e-4, "{}", norm(&clipped));
        assert!(norm(&free) > 5.0, "the test's gradient must need clipping");
    }

    #[test]
    fn state_round_trips_through_bytes_and_refuses_others() {
        let device = autodiff_device();
        let start = net(&device);
        let grads = GradientsParams::from_grads(loss(&start, 1.0, &device).backward(), &start);
        let mut adam = Adam::new(1e-5);
        adam.step(start, &grads, 1e-3, 0.5);
        let bytes = adam.to_bytes();
        assert_eq!(Adam::from_bytes(&bytes).expect("round trip"), adam);
        assert_eq!(
            Adam::from_bytes(&bytes[..bytes.len() - 1]),
            Err("truncated Adam state".to_string())
        );
        assert!(
            Adam::from_bytes(b"burn record")
                .unwrap_err()
                .contains("older cp-ppo")
        );
    }
}
