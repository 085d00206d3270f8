//! What `gymnasium.make` adds around an env's own dynamics: the time limit, the seeded RNG and the
//! reset-before-step rule. Written once here so each env file holds only its physics.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::{Action, Env, EnvError, EnvOptions, Space, Step, parse_options};

/// One environment's own dynamics, Gymnasium's `env.unwrapped`: no time limit, no RNG of its own.
pub(super) trait Dynamics: Serialize + DeserializeOwned + Send + 'static {
    /// Gymnasium id.
    const ID: &'static str;
    /// `max_episode_steps` of the Gymnasium registration.
    const MAX_EPISODE_STEPS: usize;
    /// Names of the physical state's components, in `set_state` order; empty for an env whose
    /// state Gymnasium does not let one set (the Box2D ones).
    const STATE: &'static [&'static str];
    /// The keyword arguments `gymnasium.make(id, **options)` takes; unknown ones are refused.
    type Options: Default + Serialize + DeserializeOwned;

    /// Builds the env, refusing option values outside the range Gymnasium allows.
    fn new(options: Self::Options) -> Result<Self, EnvError>;
    fn observation_space(&self) -> Space;
    fn action_space(&self) -> Space;
    /// Draws a fresh initial state from `rng`; returns its observation.
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32>;
    /// One step, drawing from `rng` what Gymnasium's step draws from `np_random`; `truncated` is
    /// left false for the time limit to decide.
    fn step(&mut self, action: Action<'_>, rng: &mut ChaCha8Rng) -> Result<Step, EnvError>;
    /// Takes a state already checked to have `STATE.len()` finite values; returns its observation.
    /// Never called when `STATE` is empty.
    fn set_state(&mut self, state: &[f64]) -> Vec<f32>;
}

/// Options of an env that `gymnasium.make` gives no keyword arguments to.
#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NoOptions {}

/// An env as `gymnasium.make` returns it: Gymnasium's `TimeLimit` (truncation once
/// `MAX_EPISODE_STEPS` steps have elapsed) and `OrderEnforcing` (reset first), plus the RNG that
/// Gymnasium keeps in `Env.np_random`.
#[derive(Serialize, Deserialize)]
pub(super) struct TimeLimit<D> {
    env: D,
    rng: ChaCha8Rng,
    /// `None` until the first reset, so that stepping before it can be refused.
    elapsed_steps: Option<usize>,
}

/// The JSON form of a snapshot: the id guards against restoring one env's state into another.
#[derive(Serialize)]
struct Snapshot<'a, T> {
    id: &'static str,
    env: &'a T,
}

impl<D: Dynamics> TimeLimit<D> {
    /// Gymnasium's defaults of every option `boxed` takes.
    pub(super) fn default_options() -> EnvOptions {
        match serde_json::to_value(D::Options::default()) {
            Ok(serde_json::Value::Object(options)) => options,
            _ => EnvOptions::new(),
        }
    }

    /// `gymnasium.make(D::ID, **options)`, `options` being a JSON object.
    pub(super) fn boxed(options: &EnvOptions) -> Result<Box<dyn Env>, EnvError> {
        Ok(Box::new(TimeLimit {
            env: D::new(parse_options(D::ID, options)?)?,
            rng: ChaCha8Rng::from_rng(&mut rand::rng()),
            elapsed_steps: None,
        }))
    }
}

impl<D: Dynamics> Env for TimeLimit<D> {
    fn id(&self) -> &'static str {
        D::ID
    }

    fn observation_space(&self) -> Space {
        self.env.observation_space()
    }

    fn action_space(&self) -> Space {
        self.env.action_space()
    }

    fn max_episode_steps(&self) -> usize {
        D::MAX_EPISODE_STEPS
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f32>, EnvError> {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        self.elapsed_steps = Some(0);
        Ok(self.env.reset(&mut self.rng))
    }

    fn step(&mut self, action: Action<'_>) -> Result<Step, EnvError> {
        let elapsed = self.elapsed_steps.ok_or(EnvError::ResetNeeded {
            env: D::ID,
            operation: "step",
        })?;
        let mut step = self.env.step(action, &mut self.rng)?;
        let elapsed = elapsed + 1;
        self.elapsed_steps = Some(elapsed);
        // `>=`, as Gymnasium: steps taken past the limit stay truncated.
        step.truncated = elapsed >= D::MAX_EPISODE_STEPS;
        Ok(step)
    }

    fn set_state(&mut self, state: &[f64]) -> Result<Vec<f32>, EnvError> {
        if self.elapsed_steps.is_none() {
            return Err(EnvError::ResetNeeded {
                env: D::ID,
                operation: "set_state",
            });
        }
        if D::STATE.is_empty() {
            return Err(EnvError::NoSettableState { env: D::ID });
        }
        if state.len() != D::STATE.len() {
            return Err(EnvError::BadState {
                env: D::ID,
                layout: D::STATE.join(", "),
                expected: D::STATE.len(),
                got: state.len(),
            });
        }
        if !state.iter().all(|v| v.is_finite()) {
            return Err(EnvError::NonFinite {
                env: D::ID,
                what: "state",
            });
        }
        Ok(self.env.set_state(state))
    }

    fn snapshot(&self) -> serde_json::Value {
        let snapshot = Snapshot {
            id: D::ID,
            env: self,
        };
        // Only numbers, strings and the ChaCha state (u128 word position below 2^64 for any run
        // that fits in time) go in, which serde_json always accepts.
        serde_json::to_value(snapshot).expect("env state serializes to JSON")
    }

    fn restore(&mut self, snapshot: &serde_json::Value) -> Result<(), EnvError> {
        let id = snapshot.get("id").and_then(serde_json::Value::as_str);
        if id != Some(D::ID) {
            return Err(EnvError::BadSnapshot(format!(
                "expected a snapshot of {}, got one of {}",
                D::ID,
                id.unwrap_or("no env id")
            )));
        }
        *self = Self::deserialize(&snapshot["env"])
            .map_err(|e| EnvError::BadSnapshot(format!("{} snapshot: {e}", D::ID)))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Action, EnvError, OwnedAction, ids, make};

    /// An action every registered env accepts, picked from its action space.
    fn some_action(env: &dyn super::Env) -> OwnedAction {
        match env.action_space() {
            super::Space::Discrete { .. } => OwnedAction::Discrete(1),
            super::Space::Box { low, .. } => OwnedAction::Continuous(vec![0.5; low.len()]),
        }
    }

    /// The envs whose physical state can be set (Gymnasium's Box2D envs have none).
    fn settable_ids() -> impl Iterator<Item = &'static str> {
        ids().iter().copied().filter(|id| {
            let mut env = make(id).expect("registered");
            env.reset(Some(0)).unwrap();
            !matches!(env.set_state(&[]), Err(EnvError::NoSettableState { .. }))
        })
    }

    #[test]
    fn step_and_set_state_before_reset_are_refused() {
        for id in ids() {
            let mut env = make(id).expect("registered");
            let action = some_action(env.as_ref());
            assert!(matches!(
                env.step(action.as_action()),
                Err(EnvError::ResetNeeded {
                    operation: "step",
                    ..
                })
            ));
            assert!(matches!(
                env.set_state(&[0.0; 4]),
                Err(EnvError::ResetNeeded {
                    operation: "set_state",
                    ..
                })
            ));
        }
    }

    #[test]
    fn truncation_comes_exactly_at_max_episode_steps_and_stays() {
        let mut env = make("Pendulum-v1").expect("registered");
        env.reset(Some(3)).unwrap();
        for step in 1..=env.max_episode_steps() {
            let outcome = env.step(Action::Continuous(&[0.0])).expect("valid action");
            assert_eq!(outcome.truncated, step == 200, "step {step}");
        }
        assert!(
            env.step(Action::Continuous(&[0.0]))
                .expect("valid action")
                .truncated
        );
        env.reset(None).unwrap();
        assert!(
            !env.step(Action::Continuous(&[0.0]))
                .expect("valid action")
                .truncated
        );
    }

    #[test]
    fn same_seed_gives_same_reset_and_none_continues_the_stream() {
        for id in ids() {
            let mut a = make(id).expect("registered");
            let mut b = make(id).expect("registered");
            let first = a.reset(Some(42)).unwrap();
            assert_eq!(first, b.reset(Some(42)).unwrap());
            let second = a.reset(None).unwrap();
            assert_ne!(first, second, "{id}");
            assert_eq!(second, b.reset(None).unwrap());
        }
    }

    #[test]
    fn set_state_checks_length_and_finiteness() {
        for id in settable_ids() {
            let mut env = make(id).expect("registered");
            env.reset(Some(0)).unwrap();
            let err = env
                .set_state(&[0.0; 3])
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            let expected_start = format!("{id} state takes ");
            assert!(err.starts_with(&expected_start), "{err}");
            assert!(err.ends_with("got 3"), "{err}");
            let len = if id == "Pendulum-v1" { 2 } else { 4 };
            let mut state = vec![0.0; len];
            state[len - 1] = f64::INFINITY;
            assert!(matches!(
                env.set_state(&state),
                Err(EnvError::NonFinite { what: "state", .. })
            ));
        }
    }

    #[test]
    fn state_errors_list_the_layout() {
        let mut env = make("Acrobot-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        let err = env.set_state(&[0.0]).err().map(|e| e.to_string());
        assert_eq!(
            err.as_deref(),
            Some("Acrobot-v1 state takes 4 values [theta1, theta2, dtheta1, dtheta2], got 1")
        );
    }

    #[test]
    fn restore_through_json_text_resumes_bit_exactly() {
        for id in ids() {
            let mut env = make(id).expect("registered");
            env.reset(Some(9)).unwrap();
            for _ in 0..7 {
                env.step(some_action(env.as_ref()).as_action())
                    .expect("valid action");
            }
            // Through text, as a checkpoint on disk would be, not only through a Value.
            let text = env.snapshot().to_string();
            let snapshot: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
            let mut resumed = make(id).expect("registered");
            resumed.restore(&snapshot).expect("own snapshot");
            for _ in 0..300 {
                let action = some_action(env.as_ref());
                let action = action.as_action();
                let (a, b) = (env.step(action), resumed.step(action));
                let (a, b) = (a.expect("valid"), b.expect("valid"));
                assert_eq!(
                    a.obs.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    b.obs.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "{id}"
                );
                assert_eq!(a.reward.to_bits(), b.reward.to_bits(), "{id}");
                assert_eq!(
                    (a.terminated, a.truncated),
                    (b.terminated, b.truncated),
                    "{id}"
                );
                if a.terminated || a.truncated {
                    assert_eq!(
                        env.reset(None).unwrap(),
                        resumed.reset(None).unwrap(),
                        "{id}: RNG restored"
                    );
                }
            }
        }
    }

    #[test]
    fn restore_refuses_another_envs_snapshot_and_garbage() {
        let mut cartpole = make("CartPole-v1").expect("registered");
        let mut acrobot = make("Acrobot-v1").expect("registered");
        acrobot.reset(Some(1)).unwrap();
        let err = cartpole
            .restore(&acrobot.snapshot())
            .err()
            .map(|e| e.to_string());
        assert_eq!(
            err.as_deref(),
            Some("invalid snapshot: expected a snapshot of CartPole-v1, got one of Acrobot-v1")
        );
        assert!(matches!(
            cartpole.restore(&serde_json::json!({"id": "CartPole-v1"})),
            Err(EnvError::BadSnapshot(_))
        ));
    }
}
