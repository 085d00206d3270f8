//! CartPole-v1 (Barto, Sutton & Anderson 1983), as Gymnasium 1.x's `CartPoleEnv`.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::time_limit::{Dynamics, NoOptions};
use super::{Action, EnvError, Space, Step, discrete_action, exact_f64};

const GRAVITY: f64 = 9.8;
const MASS_CART: f64 = 1.0;
const MASS_POLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASS_POLE + MASS_CART;
/// Half the pole's length.
const LENGTH: f64 = 0.5;
const POLE_MASS_LENGTH: f64 = MASS_POLE * LENGTH;
const FORCE_MAG: f64 = 10.0;
/// Seconds between state updates.
const TAU: f64 = 0.02;
/// 12 degrees, written as Gymnasium computes it so that the threshold has the same bits.
const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
const X_THRESHOLD: f64 = 2.4;
const RESET_BOUND: f64 = 0.05;

/// The cart and pole; the state is float64 and only the observation is float32, as in Gymnasium.
#[derive(Debug, Default, Serialize, Deserialize)]
pub(super) struct CartPole {
    /// [x, x_dot, theta, theta_dot]
    #[serde(with = "exact_f64")]
    state: [f64; 4],
    /// Whether a step of this episode has already terminated: Gymnasium pays 1 on the terminating
    /// step and 0 on any later step that is again out of bounds.
    terminated_before: bool,
}

impl CartPole {
    fn obs(&self) -> Vec<f32> {
        self.state.iter().map(|&v| v as f32).collect()
    }
}

impl Dynamics for CartPole {
    const ID: &'static str = "CartPole-v1";
    const MAX_EPISODE_STEPS: usize = 500;
    const STATE: &'static [&'static str] = &["x", "x_dot", "theta", "theta_dot"];

    type Options = NoOptions;

    fn new(_: NoOptions) -> Result<Self, EnvError> {
        Ok(Self::default())
    }

    fn observation_space(&self) -> Space {
        let high = [
            X_THRESHOLD * 2.0,
            f64::INFINITY,
            THETA_THRESHOLD * 2.0,
            f64::INFINITY,
        ]
        .map(|v| v as f32);
        Space::Box {
            low: high.map(|v| -v).to_vec(),
            high: high.to_vec(),
        }
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 2 }
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32> {
        self.state = std::array::from_fn(|_| rng.random_range(-RESET_BOUND..RESET_BOUND));
        self.terminated_before = false;
        self.obs()
    }

    fn step(&mut self, action: Action<'_>, _: &mut ChaCha8Rng) -> Result<Step, EnvError> {
        let push_right = discrete_action(Self::ID, 2, action)? == 1;
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if push_right { FORCE_MAG } else { -FORCE_MAG };
        let (sin_theta, cos_theta) = (theta.sin(), theta.cos());
        // Gymnasium's np.square is a plain multiplication (unlike `**`, see numpy::square).
        let temp = (force + POLE_MASS_LENGTH * (theta_dot * theta_dot) * sin_theta) / TOTAL_MASS;
        let theta_acc = (GRAVITY * sin_theta - cos_theta * temp)
            / (LENGTH * (4.0 / 3.0 - MASS_POLE * (cos_theta * cos_theta) / TOTAL_MASS));
        let x_acc = temp - POLE_MASS_LENGTH * theta_acc * cos_theta / TOTAL_MASS;
        // Explicit Euler: positions move with the old velocities.
        self.state = [
            x + TAU * x_dot,
            x_dot + TAU * x_acc,
            theta + TAU * theta_dot,
            theta_dot + TAU * theta_acc,
        ];
        let [x, _, theta, _] = self.state;
        let out_of_bounds = !(-X_THRESHOLD..=X_THRESHOLD).contains(&x)
            || !(-THETA_THRESHOLD..=THETA_THRESHOLD).contains(&theta);
        let reward = if out_of_bounds && self.terminated_before {
            0.0
        } else {
            1.0
        };
        self.terminated_before |= out_of_bounds;
        Ok(Step {
            obs: self.obs(),
            reward,
            terminated: out_of_bounds,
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
        let env = make("CartPole-v1").expect("registered");
        assert_eq!(env.action_space(), Space::Discrete { n: 2 });
        let high = [4.8_f32, f32::INFINITY, 0.41887903, f32::INFINITY];
        assert_eq!(
            env.observation_space(),
            Space::Box {
                low: high.map(|v| -v).to_vec(),
                high: high.to_vec()
            }
        );
        assert_eq!(env.max_episode_steps(), 500);
    }

    #[test]
    fn only_actions_zero_and_one_are_accepted() {
        let mut env = make("CartPole-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        assert!(matches!(
            env.step(Action::Discrete(2)),
            Err(EnvError::BadAction { .. })
        ));
        assert!(matches!(
            env.step(Action::Continuous(&[1.0])),
            Err(EnvError::BadAction { .. })
        ));
        assert!(env.step(Action::Discrete(0)).is_ok());
    }

    #[test]
    fn reset_draws_each_component_in_the_small_box() {
        let mut env = make("CartPole-v1").expect("registered");
        for seed in 0..50 {
            let obs = env.reset(Some(seed)).unwrap();
            assert!(obs.iter().all(|v| v.abs() < 0.05), "{obs:?}");
        }
    }

    #[test]
    fn the_terminating_step_pays_one_and_steps_after_it_pay_zero() {
        let mut env = make("CartPole-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        env.set_state(&[0.0, 0.0, 0.2, 1.0]).expect("valid state");
        let step = env.step(Action::Discrete(1)).expect("valid action");
        assert!(step.terminated && !step.truncated);
        assert_eq!(step.reward, 1.0);
        let after = env
            .step(Action::Discrete(1))
            .expect("stepping on does not fail");
        assert!(after.terminated);
        assert_eq!(after.reward, 0.0);
        env.reset(None).unwrap();
        assert_eq!(
            env.step(Action::Discrete(1)).expect("valid action").reward,
            1.0
        );
    }

    #[test]
    fn the_cart_leaving_the_track_terminates() {
        let mut env = make("CartPole-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        let obs = env.set_state(&[2.39, 1.0, 0.0, 0.0]).expect("valid state");
        assert_eq!(obs, vec![2.39_f32, 1.0, 0.0, 0.0]);
        assert!(
            env.step(Action::Discrete(0))
                .expect("valid action")
                .terminated
        );
    }

    #[test]
    fn the_threshold_has_gymnasiums_bits() {
        assert_eq!(THETA_THRESHOLD, 12.0 * 2.0 * std::f64::consts::PI / 360.0);
        assert_eq!(THETA_THRESHOLD.to_bits(), 0.20943951023931953_f64.to_bits());
    }
}
