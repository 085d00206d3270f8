//! The evaluation protocol of paper 5.1: episodes with the deterministic policy (argmax / mean)
//! on a separate env, mean and std of the return; plus `coverage_eval`, the fraction of visited
//! states whose Monte-Carlo discounted return lies in the conformal interval.

use burn::tensor::{Device, Tensor, TensorData};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::conformal::{CoverageMeter, interval};
use super::model::{ActorCritic, PolicyKind, env_action, sample_action};
use super::stop::StopSignal;
use crate::env::{Env, EnvError};

/// The result of one evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub reward_mean: f64,
    /// Population std over episodes (numpy's default, as SB3's `evaluate_policy`).
    pub reward_std: f64,
    pub returns: Vec<f64>,
    pub lengths: Vec<usize>,
    /// None when the run builds no intervals.
    pub coverage_eval: Option<f64>,
}

/// What an evaluation needs of the conformal state: q-hat and the discount of the returns.
pub struct IntervalSpec {
    pub q_hat: f64,
    pub gamma: f64,
}

/// What an evaluation plays: `episodes` episodes, episode i reset with seed `seed_base + i`
/// (wrapping), so every evaluation of a run starts from the same initial states and curves
/// compare like with like; and the intervals whose coverage it measures, if any.
pub struct EvalProtocol<'a> {
    pub episodes: usize,
    pub seed_base: u64,
    pub intervals: Option<&'a IntervalSpec>,
}

/// Plays the protocol's episodes on `env` with the deterministic policy. An abandon raised on
/// `stop` ends it between two steps, with None.
pub fn evaluate(
    model: &ActorCritic,
    policy: &PolicyKind,
    env: &mut dyn Env,
    protocol: &EvalProtocol<'_>,
    device: &Device,
    stop: &StopSignal,
) -> Result<Option<Evaluation>, EnvError> {
    let EvalProtocol {
        episodes,
        seed_base,
        intervals,
    } = *protocol;
    let obs_dim = env.observation_space().dim();
    let actor = model.host_actor();
    // Deterministic actions draw nothing; the RNG only satisfies the sampler's signature.
    let mut unused_rng = ChaCha8Rng::seed_from_u64(0);
    let mut coverage = CoverageMeter::new();
    let (mut returns, mut lengths) = (Vec::new(), Vec::new());
    for episode in 0..episodes {
        let mut obs = env.reset(Some(seed_base.wrapping_add(episode as u64)))?;
        // The visited states and their rewards, for V, sigma and the Monte-Carlo returns after
        // the episode: one batched critic pass instead of one per step.
        let (mut states, mut rewards) = (Vec::new(), Vec::new());
        loop {
            if stop.is_abandoned() {
                return Ok(None);
            }
            let head_row = actor.policy(&obs, 1);
            let action = sample_action(policy, &head_row, &actor.log_std, true, &mut unused_rng);
            let step = env.step(env_action(policy, &action.env_action))?;
            if intervals.is_some() {
                states.extend_from_slice(&obs);
            }
            rewards.push(step.reward);
            obs = step.obs;
            if step.terminated || step.truncated {
                break;
            }
        }
        if let Some(spec) = intervals {
            let (values, sigmas) = model.critic_host(Tensor::from_data(
                TensorData::new(states, [rewards.len(), obs_dim]),
                device,
            ));
            // Backwards: G_t = r_t + gamma * G_{t+1}; a truncated episode's tail is not
            // bootstrapped, so late states of truncated episodes see a shortened return.
            let mut g = 0.0;
            for (t, &reward) in rewards.iter().enumerate().rev() {
                g = reward + spec.gamma * g;
                let sigma = sigmas.as_ref().map_or(1.0, |s| s[t] as f64);
                let (lower, upper) = interval(values[t] as f64, sigma, spec.q_hat);
                coverage.add(lower, upper, g);
            }
        }
        lengths.push(rewards.len());
        returns.push(rewards.iter().sum());
    }
    let n = returns.len() as f64;
    let reward_mean = returns.iter().sum::<f64>() / n;
    let reward_std = (returns
        .iter()
        .map(|r| (r - reward_mean).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    Ok(Some(Evaluation {
        reward_mean,
        reward_std,
        returns,
        lengths,
        coverage_eval: intervals.and_then(|_| coverage.fraction()),
    }))
}
