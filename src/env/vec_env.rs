//! `n` envs of one id stepped in lockstep with automatic reset, as Stable-Baselines3's
//! `DummyVecEnv` under its `Monitor`: the layout PPO's rollouts are collected in.

use serde::{Deserialize, Serialize};

use super::remote::{RemoteVec, wire::Autoreset};
use super::{Action, Env, EnvDescription, EnvError, EnvOptions, Space, exact_f64, make_with};

/// A batch of envs of one id. Env `i` is seeded `seed + i` (SB3's convention); an env whose
/// episode ends is reset at once, continuing its own RNG stream.
pub struct VecEnv {
    id: &'static str,
    options: EnvOptions,
    members: Members,
    action_space: Space,
    obs_dim: usize,
    /// Current observation of every env, flat: env `i` at `i * obs_dim..(i + 1) * obs_dim`.
    obs: Vec<f32>,
    /// Reward summed over each env's episode so far.
    episode_returns: Vec<f64>,
    /// Steps taken in each env's episode so far.
    episode_lengths: Vec<usize>,
}

/// The envs themselves: built in and stepped here, or on an env server behind one connection.
enum Members {
    Native(Vec<Box<dyn Env>>),
    /// The service applies the time limit: the server's envs have none.
    Remote {
        envs: RemoteVec,
        max_episode_steps: usize,
    },
}

/// One env's step, before the vector's bookkeeping.
struct Moved {
    /// The step's own observation (the last of the episode when it ended).
    obs: Vec<f32>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    /// The first observation of the next episode, when the env was reset after the step.
    next: Option<Vec<f32>>,
}

/// What one step of every env returns.
#[derive(Debug, Clone, PartialEq)]
pub struct VecStep {
    /// Observations after the step, flat `[n * obs_dim]`; an env whose episode just ended shows
    /// the first observation of its next episode.
    pub obs: Vec<f32>,
    /// Reward of each env.
    pub rewards: Vec<f64>,
    /// Whether each env's episode reached a terminal state.
    pub terminated: Vec<bool>,
    /// Whether each env's episode hit the time limit.
    pub truncated: Vec<bool>,
    /// For each env whose episode just ended, its last real observation (the one to bootstrap a
    /// truncated episode's value from); `None` for the others.
    pub final_obs: Vec<Option<Vec<f32>>>,
    /// The episodes that ended in this step, in env order.
    pub finished: Vec<FinishedEpisode>,
}

/// An episode that ended, with its statistics (SB3's `Monitor` episode info).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinishedEpisode {
    /// Index of the env it ran in.
    pub env: usize,
    /// Undiscounted sum of its rewards.
    pub episode_return: f64,
    /// Number of steps it took.
    pub length: usize,
    /// Whether it ended at the time limit without reaching a terminal state.
    pub truncated: bool,
}

/// The JSON form of a `VecEnv` snapshot.
#[derive(Serialize, Deserialize)]
struct Snapshot {
    id: String,
    #[serde(default)]
    options: EnvOptions,
    envs: Vec<serde_json::Value>,
    /// The f32 observations widened to f64, which `exact_f64` carries through text exactly.
    #[serde(with = "exact_f64")]
    obs: Vec<f64>,
    #[serde(with = "exact_f64")]
    episode_returns: Vec<f64>,
    episode_lengths: Vec<usize>,
}

impl VecEnv {
    /// `n` envs of `id`, not yet reset: built in, or `n` copies on one connection to the env
    /// server of a registered remote env.
    pub fn new(id: &str, options: &EnvOptions, n: usize) -> Result<Self, EnvError> {
        if n == 0 {
            return Err(EnvError::NoEnvs);
        }
        let (id, description, members) = match super::remote_env(id, options)? {
            Some(known) => {
                let description = EnvDescription::of_remote(&known);
                let envs = RemoteVec::connect(known, n)?;
                let max_episode_steps = description.max_episode_steps;
                (
                    envs.id(),
                    description,
                    Members::Remote {
                        envs,
                        max_episode_steps,
                    },
                )
            }
            None => {
                let envs = (0..n)
                    .map(|_| make_with(id, options))
                    .collect::<Result<Vec<_>, _>>()?;
                let description = EnvDescription::of_env(envs[0].as_ref());
                (envs[0].id(), description, Members::Native(envs))
            }
        };
        let obs_dim = description.observation_space.dim();
        Ok(Self {
            id,
            options: options.clone(),
            members,
            action_space: description.action_space,
            obs_dim,
            obs: vec![0.0; n * obs_dim],
            episode_returns: vec![0.0; n],
            episode_lengths: vec![0; n],
        })
    }

    /// Gymnasium id of the envs.
    pub fn id(&self) -> &'static str {
        self.id
    }

    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.episode_returns.len()
    }

    /// Whether the envs are remote: they have no snapshot, and a resumed run starts fresh
    /// episodes.
    pub fn is_remote(&self) -> bool {
        matches!(self.members, Members::Remote { .. })
    }

    /// Space of one env's action.
    pub fn action_space(&self) -> &Space {
        &self.action_space
    }

    /// Current observations, flat `[n * obs_dim]`.
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }

    /// Starts an episode in every env: `Some(seed)` seeds env `i` with `seed + i`; `None` continues
    /// each env's stream. Returns the flat observations.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f32>, EnvError> {
        let seed_of = |i: usize| seed.map(|s| s.wrapping_add(i as u64));
        match &mut self.members {
            Members::Native(envs) => {
                for (i, env) in envs.iter_mut().enumerate() {
                    let obs = env.reset(seed_of(i))?;
                    self.obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(&obs);
                }
            }
            Members::Remote { envs, .. } => {
                let which: Vec<_> = (0..envs.num_envs()).map(|i| (i, seed_of(i))).collect();
                self.obs = envs.reset(&which)?;
            }
        }
        self.episode_returns.fill(0.0);
        self.episode_lengths.fill(0);
        Ok(self.obs.clone())
    }

    /// Steps env `i` with `actions[i]`, resetting the envs whose episode ends. All actions are
    /// checked before any env moves, so an error leaves every env as it was (a remote env's
    /// fault excepted: its server's envs are then in an unknown state).
    pub fn step(&mut self, actions: &[Action<'_>]) -> Result<VecStep, EnvError> {
        let n = self.num_envs();
        if actions.len() != n {
            return Err(EnvError::ActionCount {
                expected: n,
                got: actions.len(),
            });
        }
        for &action in actions {
            self.action_space.check_action(self.id, action)?;
        }
        let moved = self.move_members(actions)?;
        let mut out = VecStep {
            obs: Vec::new(),
            rewards: Vec::with_capacity(n),
            terminated: Vec::with_capacity(n),
            truncated: Vec::with_capacity(n),
            final_obs: vec![None; n],
            finished: Vec::new(),
        };
        for (i, step) in moved.into_iter().enumerate() {
            self.episode_returns[i] += step.reward;
            self.episode_lengths[i] += 1;
            let obs = match step.next {
                Some(next) => {
                    out.finished.push(FinishedEpisode {
                        env: i,
                        episode_return: self.episode_returns[i],
                        length: self.episode_lengths[i],
                        truncated: !step.terminated,
                    });
                    self.episode_returns[i] = 0.0;
                    self.episode_lengths[i] = 0;
                    out.final_obs[i] = Some(step.obs);
                    next
                }
                None => step.obs,
            };
            self.obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(&obs);
            out.rewards.push(step.reward);
            out.terminated.push(step.terminated);
            out.truncated.push(step.truncated);
        }
        out.obs = self.obs.clone();
        Ok(out)
    }

    /// Steps every member, resetting those whose episode ended (a remote vector in the same
    /// round trip).
    fn move_members(&mut self, actions: &[Action<'_>]) -> Result<Vec<Moved>, EnvError> {
        match &mut self.members {
            Members::Native(envs) => envs
                .iter_mut()
                .zip(actions)
                .map(|(env, &action)| {
                    let step = env.step(action)?;
                    let ended = step.terminated || step.truncated;
                    Ok(Moved {
                        next: if ended { Some(env.reset(None)?) } else { None },
                        obs: step.obs,
                        reward: step.reward,
                        terminated: step.terminated,
                        truncated: step.truncated,
                    })
                })
                .collect(),
            Members::Remote {
                envs,
                max_episode_steps,
            } => {
                // `>=`, as Gymnasium's TimeLimit: the service's limit, since the server has none.
                let cut: Vec<bool> = self
                    .episode_lengths
                    .iter()
                    .map(|&length| length + 1 >= *max_episode_steps)
                    .collect();
                let autoreset: Vec<Autoreset> = cut
                    .iter()
                    .map(|&cut| {
                        if cut {
                            Autoreset::Always
                        } else {
                            Autoreset::IfDone
                        }
                    })
                    .collect();
                let step = envs.step(actions, &autoreset)?;
                let dim = self.obs_dim;
                Ok((0..actions.len())
                    .zip(step.final_obs)
                    .map(|(i, final_obs)| {
                        let after = step.obs[i * dim..(i + 1) * dim].to_vec();
                        let (obs, next) = match final_obs {
                            Some(last) => (last, Some(after)),
                            None => (after, None),
                        };
                        Moved {
                            obs,
                            next,
                            reward: step.rewards[i],
                            terminated: step.terminated[i],
                            truncated: cut[i] || step.env_truncated[i],
                        }
                    })
                    .collect())
            }
        }
    }

    /// Full state of every env and of the episode statistics, as JSON; `from_snapshot` or
    /// `restore` continues bit-exactly from it. `null` for remote envs, which have none.
    pub fn snapshot(&self) -> serde_json::Value {
        let Members::Native(envs) = &self.members else {
            return serde_json::Value::Null;
        };
        let snapshot = Snapshot {
            id: self.id.to_owned(),
            options: self.options.clone(),
            envs: envs.iter().map(|env| env.snapshot()).collect(),
            obs: self.obs.iter().map(|&v| f64::from(v)).collect(),
            episode_returns: self.episode_returns.clone(),
            episode_lengths: self.episode_lengths.clone(),
        };
        // Only JSON values and strings go in, which serde_json always accepts.
        serde_json::to_value(snapshot).expect("vector env state serializes to JSON")
    }

    /// Rebuilds a `VecEnv` from a `snapshot`, with as many envs as it had.
    pub fn from_snapshot(snapshot: &serde_json::Value) -> Result<Self, EnvError> {
        let snapshot = Snapshot::deserialize(snapshot)
            .map_err(|e| EnvError::BadSnapshot(format!("vector env snapshot: {e}")))?;
        let mut vec_env = Self::new(&snapshot.id, &snapshot.options, snapshot.envs.len())
            .map_err(|e| EnvError::BadSnapshot(format!("vector env snapshot: {e}")))?;
        let n = vec_env.num_envs();
        if snapshot.obs.len() != n * vec_env.obs_dim
            || snapshot.episode_returns.len() != n
            || snapshot.episode_lengths.len() != n
        {
            return Err(EnvError::BadSnapshot(format!(
                "vector env snapshot of {n} {} envs needs {} observation values and {n} \
                 episode returns and lengths",
                vec_env.id,
                n * vec_env.obs_dim
            )));
        }
        let Members::Native(envs) = &mut vec_env.members else {
            return Err(EnvError::BadSnapshot(format!(
                "{} is a remote env, which has no snapshot",
                vec_env.id
            )));
        };
        for (env, env_snapshot) in envs.iter_mut().zip(&snapshot.envs) {
            env.restore(env_snapshot)?;
        }
        vec_env.obs = snapshot.obs.iter().map(|&v| v as f32).collect();
        vec_env.episode_returns = snapshot.episode_returns;
        vec_env.episode_lengths = snapshot.episode_lengths;
        Ok(vec_env)
    }

    /// Replaces this `VecEnv` by the one `snapshot` describes; on error it is left unchanged.
    pub fn restore(&mut self, snapshot: &serde_json::Value) -> Result<(), EnvError> {
        *self = Self::from_snapshot(snapshot)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::make;

    fn bits(values: &[f32]) -> Vec<u32> {
        values.iter().map(|v| v.to_bits()).collect()
    }

    /// Pushes every cart right, which ends CartPole episodes within a few dozen steps.
    fn push_right(n: usize) -> Vec<Action<'static>> {
        vec![Action::Discrete(1); n]
    }

    #[test]
    fn an_ended_episode_keeps_its_final_obs_and_the_env_starts_anew() {
        let mut envs = VecEnv::new("CartPole-v1", &EnvOptions::new(), 3).expect("registered");
        envs.reset(Some(0)).unwrap();
        let mut reference = make("CartPole-v1").expect("registered");
        reference.reset(Some(1)).unwrap();
        let mut steps = 0;
        loop {
            let out = envs.step(&push_right(3)).expect("valid actions");
            let expected = reference.step(Action::Discrete(1)).expect("valid action");
            steps += 1;
            if out.terminated[1] {
                assert!(expected.terminated);
                assert_eq!(out.final_obs[1].as_deref(), Some(expected.obs.as_slice()));
                let fresh = reference.reset(None).unwrap();
                assert_eq!(&out.obs[4..8], fresh.as_slice());
                assert!(fresh.iter().all(|v| v.abs() < 0.05));
                let episode = out.finished.iter().find(|e| e.env == 1).expect("reported");
                assert_eq!(
                    *episode,
                    FinishedEpisode {
                        env: 1,
                        episode_return: steps as f64,
                        length: steps,
                        truncated: false,
                    }
                );
                break;
            }
            assert_eq!(out.final_obs[1], None);
            assert_eq!(&out.obs[4..8], expected.obs.as_slice());
        }
    }

    #[test]
    fn env_i_is_seeded_seed_plus_i() {
        let mut envs = VecEnv::new("Acrobot-v1", &EnvOptions::new(), 4).expect("registered");
        let obs = envs.reset(Some(10)).unwrap();
        for i in 0..4 {
            let mut env = make("Acrobot-v1").expect("registered");
            assert_eq!(
                &obs[i * 6..(i + 1) * 6],
                env.reset(Some(10 + i as u64)).unwrap().as_slice()
            );
        }
    }

    #[test]
    fn same_seed_gives_the_same_trajectory() {
        let run = || {
            let mut envs = VecEnv::new("Pendulum-v1", &EnvOptions::new(), 2).expect("registered");
            let first = bits(&envs.reset(Some(7)).unwrap());
            let steps: Vec<(Vec<u32>, Vec<u64>)> = (0..450)
                .map(|t| {
                    let torque = [(t % 5) as f32 - 2.0];
                    let actions = [Action::Continuous(&torque), Action::Continuous(&torque)];
                    let out = envs.step(&actions).expect("valid actions");
                    (
                        bits(&out.obs),
                        out.rewards.iter().map(|r| r.to_bits()).collect(),
                    )
                })
                .collect();
            (first, steps)
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn truncated_episodes_are_reported_as_truncated() {
        let mut envs = VecEnv::new("Pendulum-v1", &EnvOptions::new(), 2).expect("registered");
        envs.reset(Some(0)).unwrap();
        let actions = [Action::Continuous(&[0.0]), Action::Continuous(&[0.0])];
        for _ in 0..199 {
            assert!(envs.step(&actions).expect("valid").finished.is_empty());
        }
        let out = envs.step(&actions).expect("valid");
        assert_eq!(out.truncated, vec![true, true]);
        assert_eq!(out.finished.len(), 2);
        assert!(out.finished.iter().all(|e| e.truncated && e.length == 200));
        assert!(out.final_obs.iter().all(Option::is_some));
    }

    #[test]
    fn a_bad_action_moves_no_env() {
        let mut envs = VecEnv::new("CartPole-v1", &EnvOptions::new(), 2).expect("registered");
        envs.reset(Some(3)).unwrap();
        let before = envs.snapshot();
        let err = envs.step(&[Action::Discrete(0), Action::Discrete(2)]);
        assert!(matches!(err, Err(EnvError::BadAction { .. })));
        assert!(matches!(
            envs.step(&push_right(1)),
            Err(EnvError::ActionCount {
                expected: 2,
                got: 1
            })
        ));
        assert_eq!(envs.snapshot(), before);
    }

    #[test]
    fn zero_envs_is_an_error() {
        assert!(matches!(
            VecEnv::new("CartPole-v1", &EnvOptions::new(), 0),
            Err(EnvError::NoEnvs)
        ));
        assert!(matches!(
            VecEnv::new("Nope-v0", &EnvOptions::new(), 2),
            Err(EnvError::UnknownEnv { .. })
        ));
    }

    #[test]
    fn a_snapshot_through_json_text_resumes_bit_exactly() {
        let mut envs = VecEnv::new("CartPole-v1", &EnvOptions::new(), 3).expect("registered");
        envs.reset(Some(11)).unwrap();
        let alternate = |t: usize| {
            vec![
                Action::Discrete(t % 2),
                Action::Discrete(1),
                Action::Discrete(0),
            ]
        };
        for t in 0..40 {
            envs.step(&alternate(t)).expect("valid actions");
        }
        let text = envs.snapshot().to_string();
        let mut resumed = VecEnv::from_snapshot(&serde_json::from_str(&text).expect("JSON"))
            .expect("own snapshot");
        assert_eq!(resumed.obs(), envs.obs());
        for t in 40..400 {
            let (a, b) = (envs.step(&alternate(t)), resumed.step(&alternate(t)));
            let (a, b) = (a.expect("valid"), b.expect("valid"));
            assert_eq!(a, b);
        }
    }

    #[test]
    fn restoring_a_broken_snapshot_leaves_the_env_unchanged() {
        let mut envs = VecEnv::new("Acrobot-v1", &EnvOptions::new(), 2).expect("registered");
        envs.reset(Some(0)).unwrap();
        let before = envs.snapshot();
        let mut broken = before.clone();
        broken["envs"][1] = serde_json::json!({"id": "Acrobot-v1", "env": 3});
        assert!(matches!(
            envs.restore(&broken),
            Err(EnvError::BadSnapshot(_))
        ));
        broken["envs"] = serde_json::json!([]);
        assert!(matches!(
            envs.restore(&broken),
            Err(EnvError::BadSnapshot(_))
        ));
        assert_eq!(envs.snapshot(), before);
    }
}
