//! Acrobot-v1 (Sutton 1996), as Gymnasium 1.x's `AcrobotEnv` with the "book" dynamics.
//!
//! The arithmetic follows Gymnasium's expressions operation by operation (same operands, same
//! order, `**` through the C library's `pow`), so that it agrees bit for bit rather than only
//! closely: the arm amplifies small differences (up to a billionfold over a 500-step episode).

use std::f64::consts::PI;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::numpy::square;
use super::time_limit::{Dynamics, NoOptions};
use super::{Action, EnvError, Space, Step, discrete_action, exact_f64};

/// Integration time step, seconds.
const DT: f64 = 0.2;
const L1: f64 = 1.0;
const M1: f64 = 1.0;
const M2: f64 = 1.0;
/// Positions of the links' centres of mass.
const LC1: f64 = 0.5;
const LC2: f64 = 0.5;
/// Moments of inertia of both links.
const I1: f64 = 1.0;
const I2: f64 = 1.0;
const G: f64 = 9.8;
const MAX_VEL_1: f64 = 4.0 * PI;
const MAX_VEL_2: f64 = 9.0 * PI;
/// Torque of each action on the joint between the links.
const TORQUES: [f64; 3] = [-1.0, 0.0, 1.0];
const RESET_BOUND: f64 = 0.1;

/// The two-link arm; state [theta1, theta2, dtheta1, dtheta2] in float64.
#[derive(Debug, Default, Serialize, Deserialize)]
pub(super) struct Acrobot {
    #[serde(with = "exact_f64")]
    state: [f64; 4],
}

impl Acrobot {
    fn obs(&self) -> Vec<f32> {
        let [theta1, theta2, dtheta1, dtheta2] = self.state;
        [
            theta1.cos(),
            theta1.sin(),
            theta2.cos(),
            theta2.sin(),
            dtheta1,
            dtheta2,
        ]
        .map(|v| v as f32)
        .to_vec()
    }
}

/// Time derivative of the state under `torque` (Gymnasium's `_dsdt`, book variant). Constant
/// powers such as `lc1**2` are exact products here; powers of state values go through `pow`.
fn derivatives(s: [f64; 4], torque: f64) -> [f64; 4] {
    let [theta1, theta2, dtheta1, dtheta2] = s;
    let d1 =
        M1 * (LC1 * LC1) + M2 * (L1 * L1 + LC2 * LC2 + 2.0 * L1 * LC2 * theta2.cos()) + I1 + I2;
    let d2 = M2 * (LC2 * LC2 + L1 * LC2 * theta2.cos()) + I2;
    let phi2 = M2 * LC2 * G * (theta1 + theta2 - PI / 2.0).cos();
    let phi1 = -M2 * L1 * LC2 * square(dtheta2) * theta2.sin()
        - 2.0 * M2 * L1 * LC2 * dtheta2 * dtheta1 * theta2.sin()
        + (M1 * LC1 + M2 * L1) * G * (theta1 - PI / 2.0).cos()
        + phi2;
    let ddtheta2 =
        (torque + d2 / d1 * phi1 - M2 * L1 * LC2 * square(dtheta1) * theta2.sin() - phi2)
            / (M2 * (LC2 * LC2) + I2 - square(d2) / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2]
}

/// `y + h * k`, elementwise.
fn advance(y: [f64; 4], h: f64, k: [f64; 4]) -> [f64; 4] {
    std::array::from_fn(|i| y[i] + h * k[i])
}

/// One classical Runge-Kutta step of length `DT` (Gymnasium's `rk4` over the times [0, dt]).
/// Gymnasium carries the torque as a fifth state component with derivative 0; adding `h * 0.0`
/// to it leaves it unchanged, so it is passed alongside instead.
fn rk4(y: [f64; 4], torque: f64) -> [f64; 4] {
    let half = DT / 2.0;
    let k1 = derivatives(y, torque);
    let k2 = derivatives(advance(y, half, k1), torque);
    let k3 = derivatives(advance(y, half, k2), torque);
    let k4 = derivatives(advance(y, DT, k3), torque);
    let slope = std::array::from_fn(|i| k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    advance(y, DT / 6.0, slope)
}

/// Brings an angle into [-pi, pi] by whole turns, one at a time as Gymnasium's `wrap` does (each
/// subtraction rounds, so a single `%` would differ in the last bits). Only a state set by hand can
/// be thousands of turns out; that one is first reduced by `%` so the loop cannot run for ages.
fn wrap(mut x: f64) -> f64 {
    const TURN: f64 = PI - -PI;
    const FAR: f64 = 1024.0 * TURN;
    if x.abs() > FAR {
        x %= TURN;
    }
    while x > PI {
        x -= TURN;
    }
    while x < -PI {
        x += TURN;
    }
    x
}

impl Dynamics for Acrobot {
    const ID: &'static str = "Acrobot-v1";
    const MAX_EPISODE_STEPS: usize = 500;
    const STATE: &'static [&'static str] = &["theta1", "theta2", "dtheta1", "dtheta2"];

    type Options = NoOptions;

    fn new(_: NoOptions) -> Result<Self, EnvError> {
        Ok(Self::default())
    }

    fn observation_space(&self) -> Space {
        let high = [1.0, 1.0, 1.0, 1.0, MAX_VEL_1, MAX_VEL_2].map(|v| v as f32);
        Space::Box {
            low: high.map(|v| -v).to_vec(),
            high: high.to_vec(),
        }
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: TORQUES.len() }
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32> {
        // Gymnasium stores the draw as float32; dynamics from there on are float64.
        self.state =
            std::array::from_fn(|_| f64::from(rng.random_range(-RESET_BOUND..RESET_BOUND) as f32));
        self.obs()
    }

    fn step(&mut self, action: Action<'_>, _: &mut ChaCha8Rng) -> Result<Step, EnvError> {
        let torque = TORQUES[discrete_action(Self::ID, TORQUES.len(), action)?];
        let [theta1, theta2, dtheta1, dtheta2] = rk4(self.state, torque);
        self.state = [
            wrap(theta1),
            wrap(theta2),
            dtheta1.clamp(-MAX_VEL_1, MAX_VEL_1),
            dtheta2.clamp(-MAX_VEL_2, MAX_VEL_2),
        ];
        let [theta1, theta2, ..] = self.state;
        // The tip is more than one link length above the pivot.
        let terminated = -theta1.cos() - (theta2 + theta1).cos() > 1.0;
        let reward = if terminated { 0.0 } else { -1.0 };
        Ok(Step {
            obs: self.obs(),
            reward,
            terminated,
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
    use rand::SeedableRng;

    use super::super::{Action, EnvError, Space, make};
    use super::*;

    #[test]
    fn spaces_are_gymnasiums() {
        let env = make("Acrobot-v1").expect("registered");
        assert_eq!(env.action_space(), Space::Discrete { n: 3 });
        let high = [1.0, 1.0, 1.0, 1.0, 12.566371_f32, 28.274334];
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
    fn only_actions_zero_to_two_are_accepted() {
        let mut env = make("Acrobot-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        assert!(matches!(
            env.step(Action::Discrete(3)),
            Err(EnvError::BadAction { .. })
        ));
        assert!(matches!(
            env.step(Action::Continuous(&[0.0])),
            Err(EnvError::BadAction { .. })
        ));
        assert!(env.step(Action::Discrete(2)).is_ok());
    }

    #[test]
    fn reset_values_are_float32_draws_within_a_tenth() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut acrobot = Acrobot::default();
        for _ in 0..50 {
            acrobot.reset(&mut rng);
            for v in acrobot.state {
                assert!(v.abs() <= 0.1);
                assert_eq!(f64::from(v as f32), v);
            }
        }
    }

    #[test]
    fn hanging_still_with_no_torque_barely_moves_and_pays_minus_one() {
        let mut env = make("Acrobot-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        env.set_state(&[0.0; 4]).expect("valid state");
        let step = env.step(Action::Discrete(1)).expect("valid action");
        // cos(-pi/2) is not exactly 0 in floating point, so the arm drifts by about 1e-17; these are
        // Gymnasium 1.4.0's numbers for the same step.
        let gymnasium = [
            1.0,
            -7.610731651784023e-18,
            1.0,
            5.854409249242537e-18,
            -7.610731982656268e-17,
            5.854409166524476e-17,
        ];
        assert_eq!(step.obs, gymnasium.map(|v: f64| v as f32).to_vec());
        assert_eq!(step.reward, -1.0);
        assert!(!step.terminated);
    }

    #[test]
    fn reaching_above_one_link_length_terminates_with_reward_zero() {
        let mut env = make("Acrobot-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        env.set_state(&[PI, 0.0, 0.0, 0.0]).expect("valid state");
        let step = env.step(Action::Discrete(1)).expect("valid action");
        assert!(step.terminated);
        assert_eq!(step.reward, 0.0);
    }

    #[test]
    fn velocities_are_clipped_and_angles_wrapped() {
        let mut env = make("Acrobot-v1").expect("registered");
        env.reset(Some(0)).unwrap();
        env.set_state(&[3.1, -3.1, 100.0, -100.0])
            .expect("valid state");
        let step = env.step(Action::Discrete(0)).expect("valid action");
        // Gymnasium 1.4.0's observation for the same step: both speeds at their (negative) limits.
        let gymnasium = [
            0.8453110456466675,
            -0.5342745184898376,
            0.1738802194595337,
            0.9847667813301086,
            -12.566370964050293,
            -28.274333953857422,
        ];
        assert_eq!(step.obs, gymnasium.map(|v: f64| v as f32).to_vec());
        assert_eq!(step.obs[4], -MAX_VEL_1 as f32);
        assert_eq!(step.obs[5], -MAX_VEL_2 as f32);
    }

    #[test]
    fn wrap_lands_in_minus_pi_to_pi_even_from_far_away() {
        for x in [0.0, 3.2, -3.2, 7.0 * PI, -1e5, 1e300, -1e300] {
            let wrapped = wrap(x);
            assert!((-PI..=PI).contains(&wrapped), "{x} -> {wrapped}");
        }
        assert_eq!(wrap(PI), PI);
        assert_eq!(wrap(-PI), -PI);
    }
}
