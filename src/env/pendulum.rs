//! Pendulum-v1, as Gymnasium 1.x's `PendulumEnv` under NumPy 2.

use std::f64::consts::PI;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::numpy::{remainder, square, square_f32};
use super::time_limit::Dynamics;
use super::{Action, EnvError, Space, Step, continuous_action, exact_f64};

const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f32 = 2.0;
const DT: f64 = 0.05;
const M: f64 = 1.0;
const L: f64 = 1.0;
/// `3.0 / (m * l**2)`: a Python float that NumPy 2 (NEP 50) casts to float32 when it multiplies
/// the float32 torque. `l * l` equals `l ** 2` bit for bit for l = 1.
const TORQUE_GAIN: f32 = (3.0 / (M * (L * L))) as f32;
/// Also cast to float32 by NEP 50, against the float32 `u ** 2`.
const TORQUE_COST: f32 = 0.001;
const RESET_THETA_DOT: f64 = 1.0;

/// `gymnasium.make("Pendulum-v1", g=)`: the gravity, 10.0 by default.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub(super) struct PendulumOptions {
    g: f64,
}

impl Default for PendulumOptions {
    fn default() -> Self {
        PendulumOptions { g: DEFAULT_G }
    }
}

const DEFAULT_G: f64 = 10.0;

fn default_g() -> f64 {
    DEFAULT_G
}

/// The swinging pendulum; state [theta, theta_dot] in float64.
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct Pendulum {
    #[serde(with = "exact_f64")]
    state: [f64; 2],
    /// A snapshot from before the option was taken has the default.
    #[serde(default = "default_g")]
    g: f64,
}

impl Pendulum {
    fn obs(&self) -> Vec<f32> {
        let [theta, theta_dot] = self.state;
        vec![theta.cos() as f32, theta.sin() as f32, theta_dot as f32]
    }
}

/// Angle in [-pi, pi), by NumPy's floor-style remainder as Gymnasium's `angle_normalize`.
fn angle_normalize(x: f64) -> f64 {
    remainder(x + PI, 2.0 * PI) - PI
}

impl Dynamics for Pendulum {
    const ID: &'static str = "Pendulum-v1";
    const MAX_EPISODE_STEPS: usize = 200;
    const STATE: &'static [&'static str] = &["theta", "theta_dot"];

    type Options = PendulumOptions;

    /// Gymnasium takes any g; a non-finite one is refused, as it would make every state NaN.
    fn new(options: PendulumOptions) -> Result<Self, EnvError> {
        if !options.g.is_finite() {
            return Err(EnvError::BadOptions {
                env: Self::ID,
                message: format!("g must be finite; got {}", options.g),
            });
        }
        Ok(Pendulum {
            state: [0.0; 2],
            g: options.g,
        })
    }

    fn observation_space(&self) -> Space {
        let high = vec![1.0, 1.0, MAX_SPEED as f32];
        Space::Box {
            low: high.iter().map(|v| -v).collect(),
            high,
        }
    }

    fn action_space(&self) -> Space {
        Space::Box {
            low: vec![-MAX_TORQUE],
            high: vec![MAX_TORQUE],
        }
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32> {
        self.state = [
            rng.random_range(-PI..PI),
            rng.random_range(-RESET_THETA_DOT..RESET_THETA_DOT),
        ];
        self.obs()
    }

    fn step(&mut self, action: Action<'_>, _: &mut ChaCha8Rng) -> Result<Step, EnvError> {
        let u = continuous_action(Self::ID, 1, action)?[0].clamp(-MAX_TORQUE, MAX_TORQUE);
        let [theta, theta_dot] = self.state;
        // The cost is of the state before the update. Its torque term stays float32 until the
        // float64 sum, as NumPy 2 computes it.
        let cost = square(angle_normalize(theta))
            + 0.1 * square(theta_dot)
            + f64::from(TORQUE_COST * square_f32(u));
        // `3 * g / (2 * l)` in Gymnasium's order: 15.0 exactly at the default g.
        let gravity_gain = 3.0 * self.g / (2.0 * L);
        let new_theta_dot = (theta_dot
            + (gravity_gain * theta.sin() + f64::from(TORQUE_GAIN * u)) * DT)
            .clamp(-MAX_SPEED, MAX_SPEED);
        self.state = [theta + new_theta_dot * DT, new_theta_dot];
        Ok(Step {
            obs: self.obs(),
            reward: -cost,
            terminated: false,
            truncated: false,
        })
    }

    fn set_state(&mut self, state: &[f64]) -> Vec<f32> {
        self.state.copy_from_slice(state);
        self.obs()
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Action, EnvError, Space, make};
    use super::*;

    #[test]
    fn spaces_are_gymnasiums() {
        let env = make("Pendulum-v1").expect("registered");
        assert_eq!(
            env.action_space(),
            Space::Box {
                low: vec![-2.0],
                high: vec![2.0]
            }
        );
        assert_eq!(
            env.observation_space(),
            Space::Box {
                low: vec![-1.0, -1.0, -8.0],
                high: vec![1.0, 1.0, 8.0]
            }
        );
        assert_eq!(env.max_episode_steps(), 200);
    }

    /// `g` is Gymnasium's option: its default is the env without options, bit for bit, and a
    /// weaker gravity swings the pendulum less in a step.
    #[test]
    fn gravity_is_an_option_whose_default_changes_nothing() {
        use super::super::make_with;
        let step = |options: serde_json::Value| {
            let options = options.as_object().unwrap().clone();
            let mut env = make_with("Pendulum-v1", &options).expect("valid options");
            env.reset(Some(0)).unwrap();
            env.set_state(&[1.0, 0.5]).expect("valid state");
            env.step(Action::Continuous(&[0.3])).expect("valid action")
        };
        let plain = step(serde_json::json!({}));
        assert_eq!(step(serde_json::json!({"g": 10.0})), plain);
        let weak = step(serde_json::json!({"g": 2.0}));
        assert!(weak.obs[2].abs() < plain.obs[2].abs(), "{weak:?} {plain:?}");
        assert!(matches!(
            make_with(
                "Pendulum-v1",
                serde_json::json!({"g": "x"}).as_object().unwrap()
            ),
            Err(EnvError::BadOptions { .. })
        ));
    }

    #[test]
    fn torque_beyond_the_limit_acts_as_the_limit() {
        let run = |torque: f32| {
            let mut env = make("Pendulum-v1").expect("registered");
            env.reset(Some(0)).unwrap();
            env.set_state(&[1.0, 0.5]).expect("valid state");
            env.step(Action::Continuous(&[torque]))
                .expect("valid action")
        };
        assert_eq!(run(5.0), run(2.0));
        assert_eq!(run(-1e30), run(-2.0));
        assert_ne!(run(1.0), run(2.0));
    }

    #[test]
    fn wrong_actions_are_errors() {
        let mut env = make("Pendulum-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        assert!(matches!(
            env.step(Action::Continuous(&[f32::NAN])),
            Err(EnvError::NonFinite { .. })
        ));
        assert!(matches!(
            env.step(Action::Continuous(&[])),
            Err(EnvError::BadAction { .. })
        ));
        assert!(matches!(
            env.step(Action::Discrete(0)),
            Err(EnvError::BadAction { .. })
        ));
    }

    #[test]
    fn upright_and_still_costs_nothing_and_never_terminates() {
        let mut env = make("Pendulum-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        let obs = env.set_state(&[0.0, 0.0]).expect("valid state");
        assert_eq!(obs, vec![1.0, 0.0, 0.0]);
        let step = env.step(Action::Continuous(&[0.0])).expect("valid action");
        assert_eq!(step.reward, 0.0);
        assert!(!step.terminated);
    }

    #[test]
    fn speed_is_clipped_to_eight() {
        let mut env = make("Pendulum-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        env.set_state(&[1.5, 7.99]).expect("valid state");
        let step = env.step(Action::Continuous(&[2.0])).expect("valid action");
        assert_eq!(step.obs[2], 8.0);
    }

    #[test]
    fn angle_normalize_wraps_into_minus_pi_to_pi() {
        assert_eq!(angle_normalize(0.0), 0.0);
        assert!((angle_normalize(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((angle_normalize(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        assert_eq!(angle_normalize(PI), -PI);
    }

    #[test]
    fn reset_draws_theta_in_minus_pi_to_pi_and_speed_in_minus_one_to_one() {
        let mut env = make("Pendulum-v1").expect("registered");
        for seed in 0..50 {
            let obs = env.reset(Some(seed)).unwrap();
            assert!(obs[2].abs() <= 1.0);
            assert!(((obs[0] * obs[0] + obs[1] * obs[1]) - 1.0).abs() < 1e-6);
        }
    }
}
