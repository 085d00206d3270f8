//! LunarLander-v3 as `gymnasium/envs/box2d/lunar_lander.py` (Gymnasium 1.x) builds and steps it.
//! Python computes in float64 and hands float32 to Box2D; so does this file, in the same order of
//! operations, so that the floats reaching the engine are the same.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};
use wrapped2d::b2;

use super::{
    Builder, Controller, Draws, FPS, Fixture, MotorJoint, Physics, SCALE, Sim, VIEWPORT_H,
    VIEWPORT_W, clip, scaled_polygon, vec2,
};
use crate::env::{Action, EnvError, OwnedAction, Space, Step, continuous_action, discrete_action};

const MAIN_ENGINE_POWER: f64 = 13.0;
const SIDE_ENGINE_POWER: f64 = 0.6;
const INITIAL_RANDOM: f64 = 1000.0;
const LANDER_POLY: [(f64, f64); 6] = [
    (-14.0, 17.0),
    (-17.0, 0.0),
    (-17.0, -10.0),
    (17.0, -10.0),
    (17.0, 0.0),
    (14.0, 17.0),
];
const LEG_AWAY: f64 = 20.0;
const LEG_DOWN: f64 = 18.0;
const LEG_W: f64 = 2.0;
const LEG_H: f64 = 8.0;
const LEG_SPRING_TORQUE: f64 = 40.0;
const SIDE_ENGINE_HEIGHT: f64 = 14.0;
const SIDE_ENGINE_AWAY: f64 = 12.0;
const MAIN_ENGINE_Y_LOCATION: f64 = 4.0;
const CHUNKS: usize = 11;

/// `gymnasium.make("LunarLander-v3", continuous=, gravity=, enable_wind=, wind_power=,
/// turbulence_power=)`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub(crate) struct LanderOptions {
    continuous: bool,
    gravity: f64,
    enable_wind: bool,
    wind_power: f64,
    turbulence_power: f64,
}

impl Default for LanderOptions {
    fn default() -> Self {
        LanderOptions {
            continuous: false,
            gravity: -10.0,
            enable_wind: false,
            wind_power: 15.0,
            turbulence_power: 1.5,
        }
    }
}

impl LanderOptions {
    /// Gymnasium asserts the gravity range and only warns outside the wind ranges it recommends;
    /// here all three are refused, since a run outside them is not the env the paper measured.
    fn validate(&self) -> Result<(), EnvError> {
        let bad = |message: String| {
            Err(EnvError::BadOptions {
                env: Lander::ID,
                message,
            })
        };
        if !(-12.0 < self.gravity && self.gravity < 0.0) {
            return bad(format!(
                "gravity must be between -12 and 0, both excluded; got {}",
                self.gravity
            ));
        }
        if !(0.0..=20.0).contains(&self.wind_power) {
            return bad(format!(
                "wind_power must be between 0 and 20; got {}",
                self.wind_power
            ));
        }
        if !(0.0..=2.0).contains(&self.turbulence_power) {
            return bad(format!(
                "turbulence_power must be between 0 and 2; got {}",
                self.turbulence_power
            ));
        }
        Ok(())
    }
}

/// One episode's world (its part: the lander body) and the env's bookkeeping in it.
struct Flight {
    sim: Sim<b2::BodyHandle>,
    helipad_y: f64,
    prev_shaping: Option<f64>,
    wind_idx: i64,
    torque_idx: i64,
}

pub(crate) struct Lander {
    options: LanderOptions,
    flight: Option<Flight>,
}

/// Main engine throttle (0 when off) and side engine (direction -1 left / +1 right, throttle).
struct Engines {
    main: f64,
    side: Option<(f64, f64)>,
}

impl Lander {
    fn engines(&self, action: Action<'_>) -> Result<Engines, EnvError> {
        if self.options.continuous {
            let values = continuous_action(Self::ID, 2, action)?;
            let [main, lateral] = [values[0], values[1]].map(|v| clip(f64::from(v), -1.0, 1.0));
            Ok(Engines {
                main: if main > 0.0 {
                    (clip(main, 0.0, 1.0) + 1.0) * 0.5
                } else {
                    0.0
                },
                side: (lateral.abs() > 0.5)
                    .then(|| (lateral.signum(), clip(lateral.abs(), 0.5, 1.0))),
            })
        } else {
            let index = discrete_action(Self::ID, 4, action)?;
            Ok(Engines {
                main: if index == 2 { 1.0 } else { 0.0 },
                side: matches!(index, 1 | 3).then(|| (index as f64 - 2.0, 1.0)),
            })
        }
    }

    fn noop(&self) -> Action<'static> {
        if self.options.continuous {
            Action::Continuous(&[0.0, 0.0])
        } else {
            Action::Discrete(0)
        }
    }
}

/// `tanh(sin(2 k t) + sin(pi k t))` with k = 0.01, Gymnasium's wind and turbulence profile.
fn wind_profile(index: i64) -> f64 {
    ((0.02 * index as f64).sin() + (PI * 0.01 * index as f64).sin()).tanh()
}

impl Physics for Lander {
    const ID: &'static str = "LunarLander-v3";
    const MAX_EPISODE_STEPS: usize = 1000;
    type Options = LanderOptions;

    fn new(options: LanderOptions) -> Result<Self, EnvError> {
        options.validate()?;
        Ok(Lander {
            options,
            flight: None,
        })
    }

    fn options(&self) -> &LanderOptions {
        &self.options
    }

    fn observation_space(&self) -> Space {
        let high = [2.5, 2.5, 10.0, 10.0, 2.0 * PI, 10.0, 1.0, 1.0];
        let low = [-2.5, -2.5, -10.0, -10.0, -2.0 * PI, -10.0, -0.0, -0.0];
        Space::Box {
            low: low.map(|v| v as f32).to_vec(),
            high: high.map(|v| v as f32).to_vec(),
        }
    }

    fn action_space(&self) -> Space {
        if self.options.continuous {
            Space::Box {
                low: vec![-1.0; 2],
                high: vec![1.0; 2],
            }
        } else {
            Space::Discrete { n: 4 }
        }
    }

    fn reset(&mut self, draws: &mut dyn Draws) -> Vec<f32> {
        let w = VIEWPORT_W / SCALE;
        let h = VIEWPORT_H / SCALE;
        let mut height: [f64; CHUNKS + 1] = std::array::from_fn(|_| draws.uniform(0.0, h / 2.0));
        let chunk_x: [f64; CHUNKS] = std::array::from_fn(|i| w / (CHUNKS - 1) as f64 * i as f64);
        let helipad_y = h / 4.0;
        height[CHUNKS / 2 - 2..=CHUNKS / 2 + 2].fill(helipad_y);
        // Python's height[i - 1] at i = 0 is the last chunk.
        let smooth_y: [f64; CHUNKS] = std::array::from_fn(|i| {
            0.33 * (height[(i + CHUNKS) % (CHUNKS + 1)] + height[i] + height[i + 1])
        });
        let force = (
            draws.uniform(-INITIAL_RANDOM, INITIAL_RANDOM),
            draws.uniform(-INITIAL_RANDOM, INITIAL_RANDOM),
        );
        let (wind_idx, torque_idx) = if self.options.enable_wind {
            (draws.integers(-9999, 9999), draws.integers(-9999, 9999))
        } else {
            (0, 0)
        };

        let sim = Sim::build(self.options.gravity, |builder: &mut Builder| {
            let ground = Fixture::default();
            let moon = builder.body(
                b2::BodyType::Static,
                (0.0, 0.0),
                0.0,
                &b2::EdgeShape::new_with(&vec2(0.0, 0.0), &vec2(w, 0.0)),
                &ground,
            );
            let surface = Fixture {
                friction: 0.1,
                ..ground
            };
            for i in 0..CHUNKS - 1 {
                let edge = b2::EdgeShape::new_with(
                    &vec2(chunk_x[i], smooth_y[i]),
                    &vec2(chunk_x[i + 1], smooth_y[i + 1]),
                );
                builder.fixture(moon, &edge, &surface);
            }
            let (initial_x, initial_y) = (VIEWPORT_W / SCALE / 2.0, VIEWPORT_H / SCALE);
            let lander = builder.body(
                b2::BodyType::Dynamic,
                (initial_x, initial_y),
                0.0,
                &scaled_polygon(&LANDER_POLY),
                &Fixture {
                    density: 5.0,
                    friction: 0.1,
                    restitution: 0.0,
                    category: 0x0010,
                    mask: 0x001,
                },
            );
            // The force goes on before the legs exist, as in Gymnasium.
            builder
                .0
                .body_mut(lander)
                .apply_force_to_center(&vec2(force.0, force.1), true);
            let legs = [-1.0, 1.0].map(|i: f64| {
                let leg = builder.body(
                    b2::BodyType::Dynamic,
                    (initial_x - i * LEG_AWAY / SCALE, initial_y),
                    i * 0.05,
                    &b2::PolygonShape::new_box((LEG_W / SCALE) as f32, (LEG_H / SCALE) as f32),
                    &Fixture {
                        density: 1.0,
                        restitution: 0.0,
                        category: 0x0020,
                        mask: 0x001,
                        ..Fixture::default()
                    },
                );
                builder.motor_joint(MotorJoint {
                    body_a: lander,
                    body_b: leg,
                    anchor_a: (0.0, 0.0),
                    anchor_b: (i * LEG_AWAY / SCALE, LEG_DOWN / SCALE),
                    max_torque: LEG_SPRING_TORQUE,
                    speed: 0.3 * i,
                    // The legs may travel within these angles (Gymnasium's "esoteric numbers").
                    limits: if i < 0.0 {
                        (0.9 - 0.5, 0.9)
                    } else {
                        (-0.9, -0.9 + 0.5)
                    },
                });
                leg
            });
            (lander, lander, legs)
        });
        self.flight = Some(Flight {
            sim,
            helipad_y,
            prev_shaping: None,
            wind_idx,
            torque_idx,
        });
        let noop = self.noop();
        self.step(noop, draws)
            .expect("the no-op action is in the action space")
            .obs
    }

    fn step(&mut self, action: Action<'_>, draws: &mut dyn Draws) -> Result<Step, EnvError> {
        let engines = self.engines(action)?;
        let options = &self.options;
        let flight = self.flight.as_mut().ok_or(EnvError::ResetNeeded {
            env: Self::ID,
            operation: "step",
        })?;
        let sim = &mut flight.sim;
        let lander = sim.parts;

        let contacts = sim.contacts();
        if options.enable_wind && !(contacts.legs[0] || contacts.legs[1]) {
            let wind = wind_profile(flight.wind_idx) * options.wind_power;
            flight.wind_idx += 1;
            sim.body_mut(lander)
                .apply_force_to_center(&vec2(wind, 0.0), true);
            let torque = wind_profile(flight.torque_idx) * options.turbulence_power;
            flight.torque_idx += 1;
            sim.body_mut(lander).apply_torque(torque as f32, true);
        }

        let (angle, position) = {
            let body = sim.body(lander);
            let p = body.position();
            (f64::from(body.angle()), (f64::from(p.x), f64::from(p.y)))
        };
        let tip = (angle.sin(), angle.cos());
        let side = (-tip.1, tip.0);
        let dispersion = [
            draws.uniform(-1.0, 1.0) / SCALE,
            draws.uniform(-1.0, 1.0) / SCALE,
        ];

        if engines.main > 0.0 {
            let m_power = engines.main;
            let reach = MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * dispersion[0];
            let ox = tip.0 * reach + side.0 * dispersion[1];
            let oy = -tip.1 * reach - side.1 * dispersion[1];
            let impulse_pos = vec2(position.0 + ox, position.1 + oy);
            sim.body_mut(lander).apply_linear_impulse(
                &vec2(
                    -ox * MAIN_ENGINE_POWER * m_power,
                    -oy * MAIN_ENGINE_POWER * m_power,
                ),
                &impulse_pos,
                true,
            );
        }
        if let Some((direction, s_power)) = engines.side {
            let reach = 3.0 * dispersion[1] + direction * SIDE_ENGINE_AWAY / SCALE;
            let ox = tip.0 * dispersion[0] + side.0 * reach;
            let oy = -tip.1 * dispersion[0] - side.1 * reach;
            let impulse_pos = vec2(
                position.0 + ox - tip.0 * 17.0 / SCALE,
                position.1 + oy + tip.1 * SIDE_ENGINE_HEIGHT / SCALE,
            );
            sim.body_mut(lander).apply_linear_impulse(
                &vec2(
                    -ox * SIDE_ENGINE_POWER * s_power,
                    -oy * SIDE_ENGINE_POWER * s_power,
                ),
                &impulse_pos,
                true,
            );
        }

        sim.step();

        let contacts = sim.contacts();
        let body = sim.body(lander);
        let (pos, vel) = (body.position(), body.linear_velocity());
        let (half_w, half_h) = (VIEWPORT_W / SCALE / 2.0, VIEWPORT_H / SCALE / 2.0);
        let state = [
            (f64::from(pos.x) - half_w) / half_w,
            (f64::from(pos.y) - (flight.helipad_y + LEG_DOWN / SCALE)) / half_h,
            f64::from(vel.x) * half_w / FPS,
            f64::from(vel.y) * half_h / FPS,
            f64::from(body.angle()),
            20.0 * f64::from(body.angular_velocity()) / FPS,
            f64::from(u8::from(contacts.legs[0])),
            f64::from(u8::from(contacts.legs[1])),
        ];
        let awake = body.is_awake();
        drop(body);

        let shaping = -100.0 * (state[0] * state[0] + state[1] * state[1]).sqrt()
            - 100.0 * (state[2] * state[2] + state[3] * state[3]).sqrt()
            - 100.0 * state[4].abs()
            + 10.0 * state[6]
            + 10.0 * state[7];
        let mut reward = flight
            .prev_shaping
            .map_or(0.0, |previous| shaping - previous);
        flight.prev_shaping = Some(shaping);
        // Less fuel spent is better: about -30 for a heuristic landing.
        reward -= engines.main * 0.30;
        reward -= engines.side.map_or(0.0, |(_, s_power)| s_power) * 0.03;

        let mut terminated = false;
        if contacts.hull || state[0].abs() >= 1.0 {
            terminated = true;
            reward = -100.0;
        }
        if !awake {
            terminated = true;
            reward = 100.0;
        }
        Ok(Step {
            obs: state.map(|v| v as f32).to_vec(),
            reward,
            terminated,
            truncated: false,
        })
    }
}

/// `heuristic(env, s)` of lunar_lander.py. The observation is a float32 array there and NumPy 2
/// keeps float32 when Python floats meet it, so this computes in f32.
pub(super) struct Heuristic {
    pub(super) continuous: bool,
}

impl Controller for Heuristic {
    fn act(&mut self, s: &[f32]) -> OwnedAction {
        // The angle should point towards the centre; more than 0.4 rad (22 degrees) is bad.
        let angle_targ = (s[0] * 0.5 + s[2] * 1.0).clamp(-0.4, 0.4);
        // The target height is proportional to the horizontal offset.
        let hover_targ = 0.55 * s[0].abs();
        let mut angle_todo = (angle_targ - s[4]) * 0.5 - s[5] * 1.0;
        let mut hover_todo = (hover_targ - s[1]) * 0.5 - s[3] * 0.5;
        if s[6] != 0.0 || s[7] != 0.0 {
            // Once a leg touches, only the fall speed matters.
            angle_todo = 0.0;
            hover_todo = -s[3] * 0.5;
        }
        if self.continuous {
            OwnedAction::Continuous(vec![
                (hover_todo * 20.0 - 1.0).clamp(-1.0, 1.0),
                (-angle_todo * 20.0).clamp(-1.0, 1.0),
            ])
        } else if hover_todo > angle_todo.abs() && hover_todo > 0.05 {
            OwnedAction::Discrete(2)
        } else if angle_todo < -0.05 {
            OwnedAction::Discrete(3)
        } else if angle_todo > 0.05 {
            OwnedAction::Discrete(1)
        } else {
            OwnedAction::Discrete(0)
        }
    }
}
