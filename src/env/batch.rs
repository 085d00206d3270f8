//! `n` envs of one id stepped together, each reset and stepped on its own schedule (no
//! autoreset): what certification plays its episodes in, in lock step. Built-in envs step one
//! by one; a remote env's lanes share one connection, so a step of every live lane is one
//! round trip.

use super::remote::RemoteVec;
use super::remote::wire::Autoreset;
use super::{
    Action, Env, EnvDescription, EnvError, EnvOptions, OwnedAction, Space, make_with, remote_env,
};

/// The envs of a batch.
pub struct EnvBatch {
    lanes: Lanes,
    /// What a remote lane without an episode is stepped with (the protocol steps every env).
    idle_action: OwnedAction,
    max_episode_steps: usize,
}

enum Lanes {
    Native(Vec<Box<dyn Env>>),
    Remote(RemoteVec),
}

/// What one lane's step returned.
pub struct LaneStep {
    pub obs: Vec<f32>,
    pub reward: f64,
    pub terminated: bool,
}

impl EnvBatch {
    /// `n` envs of `id`; a remote env's are reset once (unseeded) so that every lane can be
    /// stepped, whether or not it gets an episode.
    pub fn new(id: &str, options: &EnvOptions, n: usize) -> Result<EnvBatch, EnvError> {
        if n == 0 {
            return Err(EnvError::NoEnvs);
        }
        let (description, lanes) = match remote_env(id, options)? {
            Some(known) => {
                let description = EnvDescription::of_remote(&known);
                let mut envs = RemoteVec::connect(known, n)?;
                envs.reset(&(0..n).map(|i| (i, None)).collect::<Vec<_>>())?;
                (description, Lanes::Remote(envs))
            }
            None => {
                let envs = (0..n)
                    .map(|_| make_with(id, options))
                    .collect::<Result<Vec<_>, _>>()?;
                (
                    EnvDescription::of_env(envs[0].as_ref()),
                    Lanes::Native(envs),
                )
            }
        };
        let idle_action = match &description.action_space {
            Space::Discrete { .. } => OwnedAction::Discrete(0),
            Space::Box { low, high } => {
                OwnedAction::Continuous(low.iter().zip(high).map(|(l, h)| 0.5 * (l + h)).collect())
            }
        };
        Ok(EnvBatch {
            lanes,
            idle_action,
            max_episode_steps: description.max_episode_steps,
        })
    }

    pub fn len(&self) -> usize {
        match &self.lanes {
            Lanes::Native(envs) => envs.len(),
            Lanes::Remote(envs) => envs.num_envs(),
        }
    }

    /// Whether the batch has no lanes (never: `new` refuses zero).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Steps after which the env's time limit truncates an episode.
    pub fn max_episode_steps(&self) -> usize {
        self.max_episode_steps
    }

    /// Resets lane `i` with `seed` for every `(i, seed)`; their first observations, in order.
    pub fn reset(&mut self, which: &[(usize, u64)]) -> Result<Vec<Vec<f32>>, EnvError> {
        match &mut self.lanes {
            Lanes::Native(envs) => which
                .iter()
                .map(|&(lane, seed)| envs[lane].reset(Some(seed)))
                .collect(),
            Lanes::Remote(envs) => {
                let seeded: Vec<_> = which
                    .iter()
                    .map(|&(lane, seed)| (lane, Some(seed)))
                    .collect();
                let flat = envs.reset(&seeded)?;
                Ok(flat
                    .chunks_exact(envs.obs_dim())
                    .map(<[f32]>::to_vec)
                    .collect())
            }
        }
    }

    /// Lanes that will get no more episodes: a remote env's are reset (unseeded) once, because
    /// the protocol steps every env of a connection and a finished episode's env must not be
    /// stepped on; afterwards each of their steps resets them again.
    pub fn park(&mut self, lanes: &[usize]) -> Result<(), EnvError> {
        if let Lanes::Remote(envs) = &mut self.lanes
            && !lanes.is_empty()
        {
            envs.reset(&lanes.iter().map(|&i| (i, None)).collect::<Vec<_>>())?;
        }
        Ok(())
    }

    /// Steps lane `i` with `action` for every `(i, action)`, each past its time limit if asked
    /// (nothing here truncates); their steps, in order. Other lanes do not move (a remote
    /// env's, parked, are stepped with a fixed action and reset, their outcome unused).
    pub fn step(&mut self, actions: &[(usize, Action<'_>)]) -> Result<Vec<LaneStep>, EnvError> {
        match &mut self.lanes {
            Lanes::Native(envs) => actions
                .iter()
                .map(|&(lane, action)| {
                    let step = envs[lane].step(action)?;
                    Ok(LaneStep {
                        obs: step.obs,
                        reward: step.reward,
                        terminated: step.terminated,
                    })
                })
                .collect(),
            Lanes::Remote(envs) => {
                let n = envs.num_envs();
                let mut all = vec![self.idle_action.as_action(); n];
                let mut autoreset = vec![Autoreset::Always; n];
                for &(lane, action) in actions {
                    all[lane] = action;
                    autoreset[lane] = Autoreset::Never;
                }
                let step = envs.step(&all, &autoreset)?;
                let dim = envs.obs_dim();
                Ok(actions
                    .iter()
                    .map(|&(lane, _)| LaneStep {
                        obs: step.obs[lane * dim..(lane + 1) * dim].to_vec(),
                        reward: step.rewards[lane],
                        terminated: step.terminated[lane],
                    })
                    .collect())
            }
        }
    }
}
