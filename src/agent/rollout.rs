//! The rollout buffer and GAE, with Stable-Baselines3's semantics (`RolloutBuffer`,
//! `compute_returns_and_advantage`): time-major storage, `episode_starts` flags, float32.
//! Time-limit truncation is bootstrapped by the trainer before a reward enters the buffer
//! (reward += gamma * V(final observation)), exactly as SB3's `collect_rollouts` does.

use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

/// One rollout of `n_steps` steps from `n_envs` envs; index `t * n_envs + e` is step t of env e.
#[derive(Debug, Clone)]
pub struct RolloutBuffer {
    pub n_steps: usize,
    pub n_envs: usize,
    pub obs_dim: usize,
    pub action_width: usize,
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub values: Vec<f32>,
    /// sigma(s) at collection time (1.0 when the run has no uncertainty head).
    pub sigmas: Vec<f32>,
    pub rewards: Vec<f32>,
    /// Whether the observation at this index is the first of an episode.
    pub episode_starts: Vec<bool>,
    pub advantages: Vec<f32>,
    /// lambda-returns G = A + V_old: PPO's value target and CP-PPO's calibration target.
    pub returns: Vec<f32>,
}

impl RolloutBuffer {
    pub fn new(n_steps: usize, n_envs: usize, obs_dim: usize, action_width: usize) -> Self {
        let n = n_steps * n_envs;
        RolloutBuffer {
            n_steps,
            n_envs,
            obs_dim,
            action_width,
            obs: Vec::with_capacity(n * obs_dim),
            actions: Vec::with_capacity(n * action_width),
            log_probs: Vec::with_capacity(n),
            values: Vec::with_capacity(n),
            sigmas: Vec::with_capacity(n),
            rewards: Vec::with_capacity(n),
            episode_starts: Vec::with_capacity(n),
            advantages: Vec::new(),
            returns: Vec::new(),
        }
    }

    pub fn clear(&mut self) {
        for v in [
            &mut self.obs,
            &mut self.actions,
            &mut self.log_probs,
            &mut self.values,
        ] {
            v.clear();
        }
        for v in [
            &mut self.sigmas,
            &mut self.rewards,
            &mut self.advantages,
            &mut self.returns,
        ] {
            v.clear();
        }
        self.episode_starts.clear();
    }

    /// Number of transitions stored.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// GAE(lambda) backwards over the rollout (Schulman et al. 2016; SB3's loop):
    /// delta_t = r_t + gamma * V_{t+1} * (1 - start_{t+1}) - V_t,
    /// A_t = delta_t + gamma * lambda * (1 - start_{t+1}) * A_{t+1}, G_t = A_t + V_t.
    /// `last_values` is V of the observation after the last step, `last_starts` whether that
    /// observation begins a new episode.
    pub fn compute_returns_and_advantage(
        &mut self,
        last_values: &[f32],
        last_starts: &[bool],
        gamma: f32,
        gae_lambda: f32,
    ) {
        let (n_steps, n_envs) = (self.n_steps, self.n_envs);
        self.advantages = vec![0.0; n_steps * n_envs];
        for e in 0..n_envs {
            let mut last_gae = 0.0f32;
            for t in (0..n_steps).rev() {
                let i = t * n_envs + e;
                let (next_non_terminal, next_value) = if t == n_steps - 1 {
                    (f32::from(!last_starts[e]), last_values[e])
                } else {
                    let next = i + n_envs;
                    (f32::from(!self.episode_starts[next]), self.values[next])
                };
                let delta =
                    self.rewards[i] + gamma * next_value * next_non_terminal - self.values[i];
                last_gae = delta + gamma * gae_lambda * next_non_terminal * last_gae;
                self.advantages[i] = last_gae;
            }
        }
        self.returns = self
            .advantages
            .iter()
            .zip(&self.values)
            .map(|(a, v)| a + v)
            .collect();
    }

    /// A fresh random permutation cut into minibatches of `batch_size` (the last one may be
    /// shorter, as in SB3's `RolloutBuffer.get`).
    pub fn minibatch_indices(&self, batch_size: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<usize>> {
        let mut indices: Vec<usize> = (0..self.len()).collect();
        indices.shuffle(rng);
        indices.chunks(batch_size).map(<[usize]>::to_vec).collect()
    }
}

/// Per-minibatch advantage normalisation (SB3: (A - mean) / (std + 1e-8), unbiased std);
/// a single advantage is left as it is, as SB3 does.
pub fn normalize_advantages(advantages: &mut [f32]) {
    let n = advantages.len();
    if n < 2 {
        return;
    }
    let mean = advantages.iter().map(|&a| a as f64).sum::<f64>() / n as f64;
    let var = advantages
        .iter()
        .map(|&a| (a as f64 - mean).powi(2))
        .sum::<f64>()
        / (n - 1) as f64;
    let denom = var.sqrt() + 1e-8;
    for a in advantages {
        *a = ((*a as f64 - mean) / denom) as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn buffer(rewards: &[f32], values: &[f32], starts: &[bool]) -> RolloutBuffer {
        let mut b = RolloutBuffer::new(rewards.len(), 1, 1, 1);
        b.rewards = rewards.to_vec();
        b.values = values.to_vec();
        b.episode_starts = starts.to_vec();
        b
    }

    #[test]
    fn gae_matches_a_hand_computation() {
        // Three steps, no episode boundary, bootstrap from V = 0.5 after the last step.
        let mut b = buffer(&[1.0, 0.0, 2.0], &[0.1, 0.2, 0.3], &[true, false, false]);
        b.compute_returns_and_advantage(&[0.5], &[false], 0.9, 0.8);
        let d2 = 2.0 + 0.9 * 0.5 - 0.3;
        let d1 = 0.0 + 0.9 * 0.3 - 0.2;
        let d0 = 1.0 + 0.9 * 0.2 - 0.1;
        let a2 = d2;
        let a1 = d1 + 0.72 * a2;
        let a0 = d0 + 0.72 * a1;
        for (got, want) in b.advantages.iter().zip([a0, a1, a2]) {
            assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        }
        assert!((b.returns[0] - (a0 + 0.1)).abs() < 1e-6);
    }

    #[test]
    fn gae_does_not_leak_across_episode_starts() {
        // Step 1 starts a new episode: step 0's advantage must not see step 1 or later.
        let mut b = buffer(&[1.0, 5.0], &[0.0, 0.0], &[true, true]);
        b.compute_returns_and_advantage(&[100.0], &[false], 0.99, 0.95);
        assert_eq!(b.advantages[0], 1.0);
        let mut b = buffer(&[1.0, 5.0], &[0.0, 0.0], &[true, false]);
        b.compute_returns_and_advantage(&[100.0], &[true], 0.99, 0.95);
        assert_eq!(
            b.advantages[1], 5.0,
            "a new episode after the rollout cuts the bootstrap"
        );
    }

    #[test]
    fn envs_are_interleaved_time_major() {
        let mut b = RolloutBuffer::new(2, 2, 1, 1);
        // env 0 rewards 1, 1; env 1 rewards 10, 10.
        b.rewards = vec![1.0, 10.0, 1.0, 10.0];
        b.values = vec![0.0; 4];
        b.episode_starts = vec![true; 2].into_iter().chain([false; 2]).collect();
        b.compute_returns_and_advantage(&[0.0, 0.0], &[false, false], 1.0, 1.0);
        assert_eq!(b.advantages, vec![2.0, 20.0, 1.0, 10.0]);
    }

    #[test]
    fn normalized_advantages_have_zero_mean_unit_std() {
        let mut a = vec![1.0, 2.0, 3.0, 4.0];
        normalize_advantages(&mut a);
        let mean: f32 = a.iter().sum::<f32>() / 4.0;
        let var: f32 = a.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / 3.0;
        assert!(mean.abs() < 1e-6 && (var - 1.0).abs() < 1e-5);
        let mut single = vec![3.0];
        normalize_advantages(&mut single);
        assert_eq!(single, vec![3.0]);
    }

    #[test]
    fn minibatches_cover_every_index_once() {
        let b = RolloutBuffer {
            rewards: vec![0.0; 10],
            ..RolloutBuffer::new(10, 1, 1, 1)
        };
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let batches = b.minibatch_indices(4, &mut rng);
        assert_eq!(
            batches.iter().map(Vec::len).collect::<Vec<_>>(),
            vec![4, 4, 2]
        );
        let mut all: Vec<usize> = batches.concat();
        all.sort();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
    }
}
