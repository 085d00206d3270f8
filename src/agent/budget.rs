//! What a run asks of the machine, computed from its configuration before anything is
//! allocated, and the limits a server holds jobs to: so that one POST cannot ask for a rollout
//! buffer larger than the machine (the process would abort, not fail the job) or for work
//! that never ends.

use super::certify;
use super::config::{ConfigError, TrainConfig, horizon};
use super::model::ModelSpec;
use crate::env;

/// One run's demands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Demands {
    /// The rollout buffer (and the critic pass's copy of its observations), in bytes.
    pub rollout_bytes: u64,
    /// The networks and everything sized like them (training and inference copies, gradients,
    /// Adam's two moments, the checkpoint being written), in bytes.
    pub model_bytes: u64,
    /// A minibatch's activations through the graph, in bytes.
    pub minibatch_bytes: u64,
    /// What the certification keeps of its episodes in play (every lane's observations inside
    /// the time limit and rewards with their continuation), or an evaluation of one episode,
    /// whichever is more, in bytes: small for the built-in envs, but a remote env's time
    /// limit and observations are the user's.
    pub episode_bytes: u64,
    /// Env steps at most: training (whole rollouts), every evaluation at full episode length,
    /// and the certification with every continuation at full length.
    pub training_steps: u64,
    pub evaluation_steps: u64,
    pub certification_steps: u64,
    /// Updates, one metric row each.
    pub updates: u64,
}

impl Demands {
    pub fn memory_bytes(&self) -> u64 {
        self.rollout_bytes + self.model_bytes + self.minibatch_bytes + self.episode_bytes
    }

    pub fn env_steps(&self) -> u64 {
        self.training_steps + self.evaluation_steps + self.certification_steps
    }
}

/// Floats a rollout stores per env step beside the observation: the action, reward, V, sigma,
/// log-probability, advantage, return and episode start.
const STEP_FLOATS: u64 = 7;
/// Copies of the parameters alive at once (see [`Demands::model_bytes`]).
const PARAMETER_COPIES: u64 = 8;
/// Floats per hidden unit and sample that a minibatch's forward and backward keep.
const ACTIVATION_FLOATS: u64 = 24;

/// The demands of `config` (already validated: its env and options exist).
pub fn demands(config: &TrainConfig) -> Result<Demands, ConfigError> {
    let env =
        env::describe(&config.env, &config.env_options).map_err(|e| ConfigError::Invalid {
            field: "env_options",
            message: e.to_string(),
        })?;
    let spec = ModelSpec::of(config, &env);
    let rollout = config.rollout_size() as u64;
    let obs = spec.obs_dim as u64;
    let width = spec.policy.action_width() as u64;
    let updates = config.total_steps.div_ceil(rollout.max(1));
    let limit = env.max_episode_steps as u64;
    let horizon = horizon(config.gamma).map_or(0, |k| k as u64);
    // A run with certify_episodes = 0 certifies nothing, its test episodes included.
    // The greedy policy's certification, when asked, plays as many episodes again.
    let certified = match config.certify_episodes {
        0 => 0,
        n => (n + config.certify_test_episodes) as u64 * (1 + u64::from(config.certify_greedy)),
    };
    let episode = |lanes: u64, continued: u64| lanes * (limit * obs * 4 + (limit + continued) * 8);
    let episode_bytes = if certified > 0 {
        episode(certify::LANES as u64, horizon)
    } else {
        0
    }
    .max(episode(1, 0));
    Ok(Demands {
        rollout_bytes: rollout * (2 * obs + width + STEP_FLOATS) * 4,
        model_bytes: spec.parameter_count() as u64 * 4 * PARAMETER_COPIES,
        minibatch_bytes: config.batch_size as u64
            * config.hidden_dim as u64
            * ACTIVATION_FLOATS
            * 4,
        episode_bytes,
        training_steps: updates * rollout,
        evaluation_steps: (config.n_evaluations as u64 + 1) * config.eval_episodes as u64 * limit,
        certification_steps: certified * (limit + horizon),
        updates,
    })
}

/// What a server accepts of one job.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Bytes of memory one job may take (see [`Demands::memory_bytes`]).
    pub max_job_memory: u64,
    /// Env steps one job may take, evaluation and certification included.
    pub max_job_steps: u64,
    /// Updates (metric rows) one job may store.
    pub max_job_updates: u64,
}

impl Default for Limits {
    /// 2 GiB: the paper's presets take under 10 MB, a 4096-wide network about 1.1 GB.
    /// 10^9 steps: a 100M-step run with its evaluations and certification fits.
    /// 10^5 updates: the presets store 49-977.
    fn default() -> Self {
        Limits {
            max_job_memory: 2 << 30,
            max_job_steps: 1_000_000_000,
            max_job_updates: 100_000,
        }
    }
}

impl Limits {
    /// Refuses `config` beyond a limit, naming the field that asks most and the limit.
    pub fn check(&self, config: &TrainConfig) -> Result<Demands, ConfigError> {
        let d = demands(config)?;
        let refuse = |field: &'static str, message: String| ConfigError::Invalid { field, message };
        if d.memory_bytes() > self.max_job_memory {
            let parts = [
                (
                    "n_steps",
                    d.rollout_bytes,
                    format!(
                        "n_steps x n_envs = {} steps a rollout",
                        config.rollout_size()
                    ),
                ),
                (
                    "hidden_dim",
                    d.model_bytes,
                    format!("hidden_dim = {}", config.hidden_dim),
                ),
                (
                    "batch_size",
                    d.minibatch_bytes,
                    format!(
                        "batch_size = {} at hidden_dim {}",
                        config.batch_size, config.hidden_dim
                    ),
                ),
                (
                    "env",
                    d.episode_bytes,
                    format!(
                        "the episodes the certification plays at once ({} lanes of the env's \
                         time limit in observations)",
                        certify::LANES
                    ),
                ),
            ];
            let (field, _, what) = parts.into_iter().max_by_key(|p| p.1).expect("four parts");
            return Err(refuse(
                field,
                format!(
                    "the job would need about {} of memory, mostly for {what}; this server takes \
                     jobs of at most {} (--max-job-memory)",
                    gib(d.memory_bytes()),
                    gib(self.max_job_memory)
                ),
            ));
        }
        if d.env_steps() > self.max_job_steps {
            let parts = [
                ("total_steps", d.training_steps, "training"),
                (
                    "eval_episodes",
                    d.evaluation_steps,
                    "n_evaluations x eval_episodes evaluation episodes",
                ),
                (
                    "certify_episodes",
                    d.certification_steps,
                    "the certification's episodes",
                ),
            ];
            let (field, steps, what) = parts.into_iter().max_by_key(|p| p.1).expect("three parts");
            return Err(refuse(
                field,
                format!(
                    "the job could take {} env steps ({steps} for {what}); this server takes jobs \
                     of at most {} (--max-job-steps)",
                    d.env_steps(),
                    self.max_job_steps
                ),
            ));
        }
        if d.updates > self.max_job_updates {
            return Err(refuse(
                "n_steps",
                format!(
                    "total_steps / (n_steps x n_envs) = {} updates, each a stored metric point; \
                     this server takes jobs of at most {} (--max-job-updates): larger rollouts \
                     or fewer steps",
                    d.updates, self.max_job_updates
                ),
            ));
        }
        Ok(d)
    }
}

fn gib(bytes: u64) -> String {
    format!("{:.1} GiB", bytes as f64 / (1u64 << 30) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::config::{Algorithm, ConfigOverrides};

    fn config(json: serde_json::Value) -> TrainConfig {
        serde_json::from_value::<ConfigOverrides>(json)
            .unwrap()
            .resolve()
            .unwrap()
    }

    #[test]
    fn a_remote_envs_episodes_count_in_the_budget() {
        use crate::env::remote::{self, Registration, wire::WireSpace};
        let observation = WireSpace::Box {
            dtype: "float32".into(),
            shape: vec![32, 32],
            low: vec![0.0; 1024],
            high: vec![1.0; 1024],
        };
        remote::register(
            Registration {
                name: "budget-camera".into(),
                address: "127.0.0.1:1".into(),
                env_name: "Camera-v0".into(),
                env_version: "test".into(),
                observation_space: observation,
                action_space: WireSpace::Discrete { n: 3 },
                max_episode_steps: 1_000_000,
                timeout_seconds: 30.0,
            },
            Vec::new(),
        );
        let job = config(serde_json::json!({"env": "budget-camera", "n_envs": 1, "n_steps": 64}));
        let d = demands(&job).unwrap();
        // 16 lanes of a million 1024-value observations: 61 GiB, the biggest part by far.
        assert!(d.episode_bytes > 60 << 30, "{d:?}");
        let refused = Limits::default().check(&job).unwrap_err().to_string();
        assert!(refused.starts_with("invalid env: "), "{refused}");
        assert!(refused.contains("16 lanes"), "{refused}");
        let uncertified = config(serde_json::json!({"env": "budget-camera", "n_envs": 1,
                                                    "n_steps": 64, "certify_episodes": 0}));
        assert!(demands(&uncertified).unwrap().episode_bytes < d.episode_bytes / 15);
    }

    #[test]
    fn every_preset_fits_the_default_limits_with_room() {
        for env in crate::agent::config::PRESET_ENVS {
            for algorithm in [Algorithm::Ppo, Algorithm::CpPpo] {
                let c = TrainConfig::preset(env, algorithm).unwrap();
                let d = Limits::default().check(&c).unwrap();
                assert!(d.memory_bytes() < 20 << 20, "{env}: {d:?}");
                assert!(d.updates < 1000, "{env}: {d:?}");
            }
        }
    }

    #[test]
    fn the_rollout_buffer_is_counted_and_refused_by_its_fields() {
        // The POST that used to abort the server: ~60 GB of rollout.
        let c = config(
            serde_json::json!({"env": "BipedalWalker-v3", "n_steps": 1_000_000,
                                          "n_envs": 256, "total_steps": 1}),
        );
        let d = demands(&c).unwrap();
        assert_eq!(d.rollout_bytes, 256_000_000 * (2 * 24 + 4 + 7) * 4);
        let e = Limits::default().check(&c).unwrap_err().to_string();
        assert!(
            e.starts_with("invalid n_steps:") && e.contains("--max-job-memory"),
            "{e}"
        );
        assert!(
            e.contains("2.0 GiB") && e.contains("256000000 steps a rollout"),
            "{e}"
        );
    }

    #[test]
    fn a_wide_network_many_evaluations_and_many_updates_are_refused_by_their_fields() {
        let wide = config(serde_json::json!({"env": "CartPole-v1", "hidden_dim": 4096}));
        let d = Limits::default().check(&wide).unwrap();
        assert!(d.model_bytes > 1 << 30, "{d:?}");
        let tight = Limits {
            max_job_memory: 1 << 30,
            ..Limits::default()
        };
        let e = tight.check(&wide).unwrap_err().to_string();
        assert!(e.starts_with("invalid hidden_dim:"), "{e}");

        let evals = config(
            serde_json::json!({"env": "BipedalWalker-v3", "n_evaluations": 10_000,
                                              "eval_episodes": 10_000}),
        );
        let e = Limits::default().check(&evals).unwrap_err().to_string();
        assert!(
            e.starts_with("invalid eval_episodes:") && e.contains("--max-job-steps"),
            "{e}"
        );

        let rows = config(
            serde_json::json!({"env": "CartPole-v1", "n_steps": 2, "batch_size": 2,
                                             "total_steps": 1_000_000}),
        );
        let e = Limits::default().check(&rows).unwrap_err().to_string();
        assert!(
            e.starts_with("invalid n_steps:") && e.contains("500000 updates"),
            "{e}"
        );
    }
}
