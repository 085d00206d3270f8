//! Gymnasium-faithful environments in pure Rust: the same dynamics, float for float, as
//! `gymnasium.make(id)` (the env with its `TimeLimit`), checked against recorded Gymnasium
//! trajectories by `tests/fidelity.rs`.

mod acrobot;
mod batch;
mod box2d;
mod cartpole;
mod exact_f64;
mod numpy;
mod pendulum;
pub mod remote;
mod time_limit;
mod vec_env;

pub use batch::{EnvBatch, LaneStep};
pub use box2d::{Controller, DrawReplay, heuristic_controller, replay_with_draws};
pub use vec_env::{FinishedEpisode, VecEnv, VecStep};

/// The keyword arguments of `gymnasium.make(id, **options)` as a JSON object, e.g.
/// `{"continuous": true, "enable_wind": true}` for LunarLander-v3.
pub type EnvOptions = serde_json::Map<String, serde_json::Value>;

use time_limit::{Dynamics, TimeLimit};

/// Observation or action space, as Gymnasium's spaces.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Space {
    /// The integers `0..n`.
    Discrete {
        /// Number of choices.
        n: usize,
    },
    /// A box of `f32` vectors, bounded per component (bounds may be infinite).
    Box {
        /// Lower bound of each component.
        low: Vec<f32>,
        /// Upper bound of each component.
        high: Vec<f32>,
    },
}

impl Space {
    /// Number of `f32` values an element takes in a flat buffer: the box's length, or 1 for a
    /// discrete index.
    pub fn dim(&self) -> usize {
        match self {
            Space::Discrete { .. } => 1,
            Space::Box { low, .. } => low.len(),
        }
    }

    /// A uniformly random element, as Gymnasium's `space.sample()`: an index below `n`, or each
    /// component uniform within its bounds (which must be finite, as every env's action box is).
    pub fn sample(&self, rng: &mut impl rand::Rng) -> OwnedAction {
        match self {
            Space::Discrete { n } => OwnedAction::Discrete(rng.random_range(0..*n)),
            Space::Box { low, high } => OwnedAction::Continuous(
                low.iter()
                    .zip(high)
                    .map(|(&l, &h)| rng.random_range(l..=h))
                    .collect(),
            ),
        }
    }

    /// Checks that `action` fits this space taken as `env`'s action space: an index below `n`, or
    /// a finite vector of the box's length. Values outside a box's bounds are accepted, because the
    /// envs clip them as Gymnasium's do.
    pub fn check_action(&self, env: &'static str, action: Action<'_>) -> Result<(), EnvError> {
        match self {
            Space::Discrete { n } => discrete_action(env, *n, action).map(drop),
            Space::Box { low, .. } => continuous_action(env, low.len(), action).map(drop),
        }
    }
}

/// An action for one env: an index for a discrete space, a vector for a Box space.
#[derive(Debug, Clone, Copy)]
pub enum Action<'a> {
    /// Index into a [`Space::Discrete`].
    Discrete(usize),
    /// Vector for a [`Space::Box`].
    Continuous(&'a [f32]),
}

/// An action that owns its values, for code that makes actions rather than borrowing them.
#[derive(Debug, Clone, PartialEq)]
pub enum OwnedAction {
    /// Index into a [`Space::Discrete`].
    Discrete(usize),
    /// Vector for a [`Space::Box`].
    Continuous(Vec<f32>),
}

impl OwnedAction {
    /// The borrowed form `Env::step` takes.
    pub fn as_action(&self) -> Action<'_> {
        match self {
            OwnedAction::Discrete(index) => Action::Discrete(*index),
            OwnedAction::Continuous(values) => Action::Continuous(values),
        }
    }
}

/// What one env step returns (Gymnasium's step tuple without info).
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Observation after the step.
    pub obs: Vec<f32>,
    /// Reward of the step.
    pub reward: f64,
    /// The episode reached a terminal state of the task.
    pub terminated: bool,
    /// The episode hit the time limit (can be true together with `terminated`, as in Gymnasium).
    pub truncated: bool,
}

/// Everything an environment can refuse.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// `make` was given an id that is not registered.
    #[error("unknown environment `{id}`; known environments: {known}")]
    UnknownEnv {
        /// The id asked for.
        id: String,
        /// The registered ids, comma-separated.
        known: String,
    },
    /// `set_state` got the wrong number of values.
    #[error("{env} state takes {expected} values [{layout}], got {got}")]
    BadState {
        /// Env id.
        env: &'static str,
        /// Names of the state's components, in order.
        layout: String,
        /// Number of values the state has.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// The action does not belong to the env's action space.
    #[error("{env} cannot take action {got}; allowed: {allowed}")]
    BadAction {
        /// Env id.
        env: &'static str,
        /// The action given.
        got: String,
        /// What the action space accepts.
        allowed: String,
    },
    /// A state or action contained NaN or an infinity.
    #[error("{env} {what} contains NaN or infinity; only finite numbers are allowed")]
    NonFinite {
        /// Env id.
        env: &'static str,
        /// `"state"` or `"action"`.
        what: &'static str,
    },
    /// `step` or `set_state` before the first `reset` (Gymnasium's `ResetNeeded`).
    #[error("{env}: call reset before {operation}")]
    ResetNeeded {
        /// Env id.
        env: &'static str,
        /// The call that came too early.
        operation: &'static str,
    },
    /// A vector env got a different number of actions than it has envs.
    #[error(
        "got {got} actions for {expected} environments; give exactly one action per environment"
    )]
    ActionCount {
        /// Number of envs.
        expected: usize,
        /// Number of actions given.
        got: usize,
    },
    /// A vector env of zero envs was asked for.
    #[error("a vector env needs at least 1 environment, got 0")]
    NoEnvs,
    /// `make_with` got an unknown option or a value outside its allowed range.
    #[error("invalid options for {env}: {message}")]
    BadOptions {
        /// Env id.
        env: &'static str,
        /// What is wrong, naming the allowed options or range.
        message: String,
    },
    /// `set_state` on an env whose state Gymnasium does not let one set.
    #[error(
        "{env} has no settable state (Gymnasium's Box2D envs and remote envs have none); use reset instead"
    )]
    NoSettableState {
        /// Env id.
        env: &'static str,
    },
    /// `replay_with_draws` got recorded draws that the env does not draw alike.
    #[error("{env} does not draw like the recording: {message}")]
    BadDraws {
        /// Env id.
        env: &'static str,
        /// The first draw that does not fit.
        message: String,
    },
    /// `restore` got a value that is not a snapshot of this kind of env.
    #[error("invalid snapshot: {0}")]
    BadSnapshot(String),
    /// A remote env's server could not be reached, stalled, or sent what the protocol forbids.
    #[error("remote env {env}: {message}")]
    Remote {
        /// The registered name.
        env: &'static str,
        /// What kind of fault.
        fault: remote::RemoteFault,
        /// What was wrong, for a person.
        message: String,
    },
}

/// A Gymnasium environment with its TimeLimit applied, as `gymnasium.make` returns it.
pub trait Env: Send {
    /// Gymnasium id, e.g. `"CartPole-v1"`.
    fn id(&self) -> &'static str;
    /// Space of the observations.
    fn observation_space(&self) -> Space;
    /// Space of the actions.
    fn action_space(&self) -> Space;
    /// Steps after which the time limit truncates an episode.
    fn max_episode_steps(&self) -> usize;
    /// Starts an episode. `Some(seed)` reseeds the env's own RNG (as Gymnasium's reset(seed=...));
    /// `None` continues its stream. An env that was never seeded draws its seed from the OS, as
    /// Gymnasium's does. Only a remote env fails here (its server is gone or refuses).
    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f32>, EnvError>;
    /// Advances one step. A wrong action, or a step before the first reset, is an error, never a
    /// panic. Stepping on after the episode ended is allowed and follows Gymnasium.
    fn step(&mut self, action: Action<'_>) -> Result<Step, EnvError>;
    /// Overwrite the physical state after reset (CartPole [x, x_dot, theta, theta_dot]; Pendulum
    /// [theta, theta_dot]; Acrobot [theta1, theta2, dtheta1, dtheta2]); returns the observation of
    /// that state. Validates length and finiteness. The elapsed step count is left alone, as when
    /// Gymnasium's `env.unwrapped.state` is assigned.
    fn set_state(&mut self, state: &[f64]) -> Result<Vec<f32>, EnvError>;
    /// Full state (physics, elapsed steps, RNG) as JSON so that a training run can resume
    /// bit-exactly, also through JSON text; restore() is its inverse.
    fn snapshot(&self) -> serde_json::Value;
    /// Puts back a state taken by `snapshot` of an env with the same id.
    fn restore(&mut self, snapshot: &serde_json::Value) -> Result<(), EnvError>;
}

/// One registry row: an id and how to build its env.
struct Registered {
    id: &'static str,
    make: fn(&EnvOptions) -> Result<Box<dyn Env>, EnvError>,
    default_options: fn() -> EnvOptions,
}

const fn register<D: Dynamics>() -> Registered {
    Registered {
        id: D::ID,
        make: TimeLimit::<D>::boxed,
        default_options: TimeLimit::<D>::default_options,
    }
}

/// Every env `make` knows; adding one is its `mod` line above and its line here.
const REGISTRY: &[Registered] = &[
    register::<cartpole::CartPole>(),
    register::<pendulum::Pendulum>(),
    register::<acrobot::Acrobot>(),
    register::<box2d::LunarLander>(),
    register::<box2d::BipedalWalker>(),
];

const IDS: [&str; REGISTRY.len()] = {
    let mut ids = [""; REGISTRY.len()];
    let mut i = 0;
    while i < ids.len() {
        ids[i] = REGISTRY[i].id;
        i += 1;
    }
    ids
};

/// The registry: builds the env registered under `id` with Gymnasium's default options, not yet
/// reset.
pub fn make(id: &str) -> Result<Box<dyn Env>, EnvError> {
    make_with(id, &EnvOptions::new())
}

/// `gymnasium.make(id, **options)`: unknown options and values outside Gymnasium's ranges are
/// refused with the allowed ones named. A remote env (in [`remote`]'s catalog) is connected to;
/// it takes no options (its server sets them).
pub fn make_with(id: &str, options: &EnvOptions) -> Result<Box<dyn Env>, EnvError> {
    match remote_env(id, options)? {
        Some(known) => Ok(Box::new(remote::RemoteEnv::connect(known)?)),
        None => (registered(id)?.make)(options),
    }
}

/// A remote env's catalog entry when `id` names one (and no built-in env does).
fn remote_env(
    id: &str,
    options: &EnvOptions,
) -> Result<Option<std::sync::Arc<remote::KnownEnv>>, EnvError> {
    if REGISTRY.iter().any(|entry| entry.id == id) {
        return Ok(None);
    }
    let Some(known) = remote::lookup(id) else {
        return Ok(None);
    };
    if !options.is_empty() {
        return Err(EnvError::BadOptions {
            env: known.id(),
            message: "a remote env takes no env_options: its env server sets them \
                      (--env-option key=value)"
                .into(),
        });
    }
    Ok(Some(known))
}

/// What a job needs to know of an env before it runs: its spaces and time limit.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvDescription {
    pub observation_space: Space,
    pub action_space: Space,
    pub max_episode_steps: usize,
    /// A remote env: it has no snapshot, so a resumed run starts fresh episodes.
    pub remote: bool,
}

impl EnvDescription {
    /// A built-in env's, read off one made of it.
    fn of_env(env: &dyn Env) -> EnvDescription {
        EnvDescription {
            observation_space: env.observation_space(),
            action_space: env.action_space(),
            max_episode_steps: env.max_episode_steps(),
            remote: false,
        }
    }

    /// A remote env's, from its registration.
    fn of_remote(known: &remote::KnownEnv) -> EnvDescription {
        let registration = &known.registration;
        EnvDescription {
            observation_space: registration.observation_space(),
            action_space: registration.action_space(),
            max_episode_steps: registration.max_episode_steps,
            remote: true,
        }
    }
}

/// The spaces and time limit of `make_with(id, options)` without connecting to a remote env.
pub fn describe(id: &str, options: &EnvOptions) -> Result<EnvDescription, EnvError> {
    match remote_env(id, options)? {
        Some(known) => Ok(EnvDescription::of_remote(&known)),
        None => Ok(EnvDescription::of_env(
            (registered(id)?.make)(options)?.as_ref(),
        )),
    }
}

/// Whether `id` is one of the built-in envs.
pub fn is_builtin(id: &str) -> bool {
    REGISTRY.iter().any(|entry| entry.id == id)
}

/// Every option `make_with(id, ..)` takes, with Gymnasium's default values.
pub fn default_options(id: &str) -> Result<EnvOptions, EnvError> {
    Ok((registered(id)?.default_options)())
}

fn registered(id: &str) -> Result<&'static Registered, EnvError> {
    REGISTRY
        .iter()
        .find(|entry| entry.id == id)
        .ok_or_else(|| EnvError::UnknownEnv {
            id: id.to_owned(),
            known: format!("{}, or a registered remote env", ids().join(", ")),
        })
}

/// The ids `make` accepts, in registration order.
pub fn ids() -> &'static [&'static str] {
    &IDS
}

/// `options` as an env's typed options: unknown names, wrong types and missing values are refused
/// with serde's message, which lists the allowed names.
fn parse_options<O: serde::de::DeserializeOwned>(
    env: &'static str,
    options: &EnvOptions,
) -> Result<O, EnvError> {
    O::deserialize(serde_json::Value::Object(options.clone())).map_err(|e| EnvError::BadOptions {
        env,
        message: e.to_string(),
    })
}

/// The index inside a discrete action, if it is one and below `n`.
fn discrete_action(env: &'static str, n: usize, action: Action<'_>) -> Result<usize, EnvError> {
    match action {
        Action::Discrete(index) if index < n => Ok(index),
        _ => Err(EnvError::BadAction {
            env,
            got: describe_action(action),
            allowed: format!(
                "a discrete action, an integer in 0..={}",
                n.saturating_sub(1)
            ),
        }),
    }
}

/// The vector inside a continuous action, if it is one of length `dim` and finite.
fn continuous_action<'a>(
    env: &'static str,
    dim: usize,
    action: Action<'a>,
) -> Result<&'a [f32], EnvError> {
    match action {
        Action::Continuous(values) if values.len() == dim => {
            if values.iter().all(|v| v.is_finite()) {
                Ok(values)
            } else {
                Err(EnvError::NonFinite {
                    env,
                    what: "action",
                })
            }
        }
        _ => Err(EnvError::BadAction {
            env,
            got: describe_action(action),
            allowed: format!("a continuous action, a list of {dim} finite numbers"),
        }),
    }
}

fn describe_action(action: Action<'_>) -> String {
    match action {
        Action::Discrete(index) => format!("{index} (discrete)"),
        Action::Continuous(values) => format!("{values:?} (continuous, {} values)", values.len()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn make_builds_every_registered_id_and_nothing_else() {
        assert_eq!(
            ids(),
            [
                "CartPole-v1",
                "Pendulum-v1",
                "Acrobot-v1",
                "LunarLander-v3",
                "BipedalWalker-v3"
            ]
        );
        for id in ids() {
            assert_eq!(make(id).map(|env| env.id()).ok(), Some(*id));
        }
        let message = make("CartPole-v0")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert_eq!(
            message,
            "unknown environment `CartPole-v0`; known environments: CartPole-v1, Pendulum-v1, \
             Acrobot-v1, LunarLander-v3, BipedalWalker-v3, or a registered remote env"
        );
    }

    #[test]
    fn space_dim_is_box_length_or_one_for_discrete() {
        assert_eq!(Space::Discrete { n: 3 }.dim(), 1);
        assert_eq!(
            Space::Box {
                low: vec![0.0; 4],
                high: vec![1.0; 4]
            }
            .dim(),
            4
        );
    }

    #[test]
    fn space_serializes_with_a_type_tag() {
        let json = serde_json::to_value(Space::Discrete { n: 2 }).ok();
        assert_eq!(json, Some(serde_json::json!({"type": "discrete", "n": 2})));
        let json = serde_json::to_value(Space::Box {
            low: vec![-2.0],
            high: vec![2.0],
        })
        .ok();
        assert_eq!(
            json,
            Some(serde_json::json!({"type": "box", "low": [-2.0], "high": [2.0]}))
        );
    }

    #[test]
    fn check_action_names_the_problem_and_the_allowed_values() {
        let discrete = Space::Discrete { n: 3 };
        assert!(
            discrete
                .check_action("Acrobot-v1", Action::Discrete(2))
                .is_ok()
        );
        let message = discrete
            .check_action("Acrobot-v1", Action::Discrete(3))
            .err()
            .map(|e| e.to_string());
        assert_eq!(
            message.as_deref(),
            Some(
                "Acrobot-v1 cannot take action 3 (discrete); allowed: a discrete action, an integer in 0..=2"
            )
        );

        let boxed = Space::Box {
            low: vec![-2.0],
            high: vec![2.0],
        };
        assert!(
            boxed
                .check_action("Pendulum-v1", Action::Continuous(&[7.0]))
                .is_ok()
        );
        let message = boxed
            .check_action("Pendulum-v1", Action::Continuous(&[1.0, 2.0]))
            .err()
            .map(|e| e.to_string());
        assert_eq!(
            message.as_deref(),
            Some(
                "Pendulum-v1 cannot take action [1.0, 2.0] (continuous, 2 values); \
                 allowed: a continuous action, a list of 1 finite numbers"
            )
        );
        assert!(matches!(
            boxed.check_action("Pendulum-v1", Action::Continuous(&[f32::NAN])),
            Err(EnvError::NonFinite { what: "action", .. })
        ));
        assert!(matches!(
            boxed.check_action("Pendulum-v1", Action::Discrete(0)),
            Err(EnvError::BadAction { .. })
        ));
    }
}
