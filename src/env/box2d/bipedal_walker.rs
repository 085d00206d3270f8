//! BipedalWalker-v3 as `gymnasium/envs/box2d/bipedal_walker.py` (Gymnasium 1.x) builds and steps
//! it, float64 arithmetic handed to Box2D's float32 in Python's order of operations.
//!
//! One deliberate difference: Gymnasium keeps one Box2D world for the env's life and destroys the
//! bodies at each reset, so the engine's internal allocation order (and with it the order contacts
//! are solved in) depends on every earlier episode; here each reset builds a fresh world, as
//! Gymnasium's own LunarLander-v3 does since it fixed exactly that non-determinism. An episode is
//! then a function of its seed and actions alone, which the snapshot's replay relies on.

use serde::{Deserialize, Serialize};
use wrapped2d::b2;

use super::{
    Builder, Controller, Draws, FPS, Fixture, MotorJoint, Physics, SCALE, Sim, VIEWPORT_H,
    VIEWPORT_W, scaled_polygon, vec2,
};
use crate::env::{Action, EnvError, OwnedAction, Space, Step, continuous_action};

const MOTORS_TORQUE: f64 = 80.0;
const SPEED_HIP: f64 = 4.0;
const SPEED_KNEE: f64 = 6.0;
const LIDAR_RANGE: f64 = 160.0 / SCALE;
const INITIAL_RANDOM: f64 = 5.0;
const HULL_POLY: [(f64, f64); 5] = [
    (-30.0, 9.0),
    (6.0, 9.0),
    (34.0, 1.0),
    (34.0, -8.0),
    (-30.0, -8.0),
];
const LEG_DOWN: f64 = -8.0 / SCALE;
const LEG_W: f64 = 8.0 / SCALE;
const LEG_H: f64 = 34.0 / SCALE;
const TERRAIN_STEP: f64 = 14.0 / SCALE;
const TERRAIN_LENGTH: usize = 200;
const TERRAIN_HEIGHT: f64 = VIEWPORT_H / SCALE / 4.0;
const TERRAIN_GRASS: i64 = 10;
const TERRAIN_STARTPAD: i64 = 20;
const FRICTION: f64 = 2.5;

/// `gymnasium.make("BipedalWalker-v3", hardcore=)`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub(crate) struct WalkerOptions {
    hardcore: bool,
}

/// The parts a walk moves and reads: `legs` as Gymnasium's list (upper, lower, upper, lower) and
/// `joints` (hip, knee, hip, knee).
#[derive(Clone, Copy)]
struct Robot {
    hull: b2::BodyHandle,
    legs: [b2::BodyHandle; 4],
    joints: [b2::JointHandle; 4],
}

struct Walk {
    sim: Sim<Robot>,
    prev_shaping: Option<f64>,
}

pub(crate) struct Walker {
    options: WalkerOptions,
    walk: Option<Walk>,
}

#[derive(Clone, Copy, PartialEq)]
enum Ground {
    Grass,
    Stump,
    Stairs,
    Pit,
}

/// The terrain's surface points and the obstacle polygons met on the way, in creation order.
struct Terrain {
    x: Vec<f64>,
    y: Vec<f64>,
    obstacles: Vec<[(f64, f64); 4]>,
}

/// `_generate_terrain(hardcore)`: the same state machine, the same draws in the same order.
fn generate_terrain(hardcore: bool, draws: &mut dyn Draws) -> Terrain {
    let mut terrain = Terrain {
        x: Vec::with_capacity(TERRAIN_LENGTH),
        y: Vec::with_capacity(TERRAIN_LENGTH),
        obstacles: Vec::new(),
    };
    let mut state = Ground::Grass;
    let mut velocity = 0.0f64;
    let mut y = TERRAIN_HEIGHT;
    let mut counter = TERRAIN_STARTPAD;
    let mut oneshot = false;
    let (mut stair_steps, mut stair_width, mut stair_height) = (0i64, 0i64, 0i64);
    let mut original_y = 0.0;
    for i in 0..TERRAIN_LENGTH {
        let x = i as f64 * TERRAIN_STEP;
        terrain.x.push(x);
        match (state, oneshot) {
            (Ground::Grass, false) => {
                velocity = 0.8 * velocity + 0.01 * sign(TERRAIN_HEIGHT - y);
                if i as i64 > TERRAIN_STARTPAD {
                    velocity += draws.uniform(-1.0, 1.0) / SCALE;
                }
                y += velocity;
            }
            (Ground::Pit, true) => {
                counter = draws.integers(3, 5);
                let poly = [
                    (x, y),
                    (x + TERRAIN_STEP, y),
                    (x + TERRAIN_STEP, y - 4.0 * TERRAIN_STEP),
                    (x, y - 4.0 * TERRAIN_STEP),
                ];
                terrain.obstacles.push(poly);
                terrain
                    .obstacles
                    .push(poly.map(|(px, py)| (px + TERRAIN_STEP * counter as f64, py)));
                counter += 2;
                original_y = y;
            }
            (Ground::Pit, false) => {
                y = original_y;
                if counter > 1 {
                    y -= 4.0 * TERRAIN_STEP;
                }
            }
            (Ground::Stump, true) => {
                counter = draws.integers(1, 3);
                let size = counter as f64 * TERRAIN_STEP;
                terrain.obstacles.push([
                    (x, y),
                    (x + size, y),
                    (x + size, y + size),
                    (x, y + size),
                ]);
            }
            (Ground::Stairs, true) => {
                stair_height = if draws.uniform(0.0, 1.0) > 0.5 { 1 } else { -1 };
                stair_width = draws.integers(4, 5);
                stair_steps = draws.integers(3, 5);
                original_y = y;
                for s in 0..stair_steps {
                    let left = x + (s * stair_width) as f64 * TERRAIN_STEP;
                    let right = x + ((1 + s) * stair_width) as f64 * TERRAIN_STEP;
                    let top = y + (s * stair_height) as f64 * TERRAIN_STEP;
                    let bottom = y + (-1 + s * stair_height) as f64 * TERRAIN_STEP;
                    terrain.obstacles.push([
                        (left, top),
                        (right, top),
                        (right, bottom),
                        (left, bottom),
                    ]);
                }
                counter = stair_steps * stair_width;
            }
            (Ground::Stairs, false) => {
                let s = stair_steps * stair_width - counter - stair_height;
                let n = s as f64 / stair_width as f64;
                y = original_y + (n * stair_height as f64) * TERRAIN_STEP;
            }
            (Ground::Grass, true) | (Ground::Stump, false) => {}
        }
        oneshot = false;
        terrain.y.push(y);
        counter -= 1;
        if counter == 0 {
            counter = draws.integers(TERRAIN_GRASS / 2, TERRAIN_GRASS);
            state = if state == Ground::Grass && hardcore {
                match draws.integers(1, 4) {
                    1 => Ground::Stump,
                    2 => Ground::Stairs,
                    _ => Ground::Pit,
                }
            } else {
                Ground::Grass
            };
            oneshot = true;
        }
    }
    terrain
}

/// `np.sign` of a float64.
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl Walker {
    /// The hull, then per side (left first) the upper leg, its hip, the lower leg and its knee:
    /// Gymnasium's creation order.
    fn build_robot(
        builder: &mut Builder,
        force_x: f64,
    ) -> (Robot, b2::BodyHandle, [b2::BodyHandle; 2]) {
        let init_x = TERRAIN_STEP * TERRAIN_STARTPAD as f64 / 2.0;
        let init_y = TERRAIN_HEIGHT + 2.0 * LEG_H;
        let hull = builder.body(
            b2::BodyType::Dynamic,
            (init_x, init_y),
            0.0,
            &scaled_polygon(&HULL_POLY),
            &Fixture {
                density: 5.0,
                friction: 0.1,
                restitution: 0.0,
                category: 0x0020,
                mask: 0x001,
            },
        );
        builder
            .0
            .body_mut(hull)
            .apply_force_to_center(&vec2(force_x, 0.0), true);
        let limb = Fixture {
            density: 1.0,
            restitution: 0.0,
            category: 0x0020,
            mask: 0x001,
            ..Fixture::default()
        };
        // Left side first: `map` runs in order, so the bodies are created in Gymnasium's order.
        let [(upper0, hip0, lower0, knee0), (upper1, hip1, lower1, knee1)] =
            [-1.0f64, 1.0].map(|i| {
                let upper = builder.body(
                    b2::BodyType::Dynamic,
                    (init_x, init_y - LEG_H / 2.0 - LEG_DOWN),
                    i * 0.05,
                    &b2::PolygonShape::new_box((LEG_W / 2.0) as f32, (LEG_H / 2.0) as f32),
                    &limb,
                );
                let hip = builder.motor_joint(MotorJoint {
                    body_a: hull,
                    body_b: upper,
                    anchor_a: (0.0, LEG_DOWN),
                    anchor_b: (0.0, LEG_H / 2.0),
                    max_torque: MOTORS_TORQUE,
                    speed: i,
                    limits: (-0.8, 1.1),
                });
                let lower = builder.body(
                    b2::BodyType::Dynamic,
                    (init_x, init_y - LEG_H * 3.0 / 2.0 - LEG_DOWN),
                    i * 0.05,
                    &b2::PolygonShape::new_box((0.8 * LEG_W / 2.0) as f32, (LEG_H / 2.0) as f32),
                    &limb,
                );
                let knee = builder.motor_joint(MotorJoint {
                    body_a: upper,
                    body_b: lower,
                    anchor_a: (0.0, -LEG_H / 2.0),
                    anchor_b: (0.0, LEG_H / 2.0),
                    max_torque: MOTORS_TORQUE,
                    speed: 1.0,
                    limits: (-1.6, -0.1),
                });
                (upper, hip, lower, knee)
            });
        let legs = [upper0, lower0, upper1, lower1];
        let joints = [hip0, knee0, hip1, knee1];
        (Robot { hull, legs, joints }, hull, [legs[1], legs[3]])
    }
}

impl Physics for Walker {
    const ID: &'static str = "BipedalWalker-v3";
    const MAX_EPISODE_STEPS: usize = 1600;
    type Options = WalkerOptions;

    fn new(options: WalkerOptions) -> Result<Self, EnvError> {
        Ok(Walker {
            options,
            walk: None,
        })
    }

    fn options(&self) -> &WalkerOptions {
        &self.options
    }

    fn observation_space(&self) -> Space {
        use std::f64::consts::PI;
        let high = [
            PI, 5.0, 5.0, 5.0, PI, 5.0, PI, 5.0, 5.0, PI, 5.0, PI, 5.0, 5.0,
        ];
        let low = [
            -PI, -5.0, -5.0, -5.0, -PI, -5.0, -PI, -5.0, -0.0, -PI, -5.0, -PI, -5.0, -0.0,
        ];
        let lidar = std::iter::repeat_n(1.0f32, 10);
        Space::Box {
            low: low
                .iter()
                .map(|&v| v as f32)
                .chain(lidar.clone().map(|v| -v))
                .collect(),
            high: high.iter().map(|&v| v as f32).chain(lidar).collect(),
        }
    }

    fn action_space(&self) -> Space {
        Space::Box {
            low: vec![-1.0; 4],
            high: vec![1.0; 4],
        }
    }

    fn reset(&mut self, draws: &mut dyn Draws) -> Vec<f32> {
        let terrain = generate_terrain(self.options.hardcore, draws);
        // `_generate_clouds`: clouds are only rendered, but their draws are made all the same so
        // that the stream (and a recorded Gymnasium draw sequence) lines up.
        for _ in 0..TERRAIN_LENGTH / 20 {
            draws.uniform(0.0, TERRAIN_LENGTH as f64);
            for _ in 0..5 * 2 {
                draws.uniform(0.0, 5.0 * TERRAIN_STEP);
            }
        }
        let force_x = draws.uniform(-INITIAL_RANDOM, INITIAL_RANDOM);
        let sim = Sim::build(-10.0, |builder: &mut Builder| {
            let ground = Fixture {
                friction: FRICTION,
                ..Fixture::default()
            };
            for poly in &terrain.obstacles {
                let points = poly.map(|(x, y)| vec2(x, y));
                builder.body(
                    b2::BodyType::Static,
                    (0.0, 0.0),
                    0.0,
                    &b2::PolygonShape::new_with(&points),
                    &ground,
                );
            }
            for i in 0..TERRAIN_LENGTH - 1 {
                let edge = b2::EdgeShape::new_with(
                    &vec2(terrain.x[i], terrain.y[i]),
                    &vec2(terrain.x[i + 1], terrain.y[i + 1]),
                );
                builder.body(b2::BodyType::Static, (0.0, 0.0), 0.0, &edge, &ground);
            }
            Self::build_robot(builder, force_x)
        });
        self.walk = Some(Walk {
            sim,
            prev_shaping: None,
        });
        self.step(Action::Continuous(&[0.0; 4]), draws)
            .expect("the zero action is in the action space")
            .obs
    }

    fn step(&mut self, action: Action<'_>, _: &mut dyn Draws) -> Result<Step, EnvError> {
        let action = continuous_action(Self::ID, 4, action)?;
        let walk = self.walk.as_mut().ok_or(EnvError::ResetNeeded {
            env: Self::ID,
            operation: "step",
        })?;
        let sim = &mut walk.sim;
        let Robot { hull, legs, joints } = sim.parts;
        for ((&joint, &a), speed) in joints
            .iter()
            .zip(action)
            .zip([SPEED_HIP, SPEED_KNEE, SPEED_HIP, SPEED_KNEE])
        {
            // The action is float32, and NumPy 2 keeps float32 when Python numbers meet it.
            let mut motor = sim.revolute(joint);
            motor.set_motor_speed(speed as f32 * sign(f64::from(a)) as f32);
            motor.set_max_motor_torque(MOTORS_TORQUE as f32 * a.abs().min(1.0));
        }

        sim.step();

        let (pos, vel, angle, angular_velocity) = {
            let body = sim.body(hull);
            (
                *body.position(),
                *body.linear_velocity(),
                body.angle(),
                body.angular_velocity(),
            )
        };
        let walker_bodies = [hull, legs[0], legs[1], legs[2], legs[3]];
        let lidar: [f64; 10] = std::array::from_fn(|i| {
            let ray = 1.5 * i as f64 / 10.0;
            let end = vec2(
                f64::from(pos.x) + ray.sin() * LIDAR_RANGE,
                f64::from(pos.y) - ray.cos() * LIDAR_RANGE,
            );
            let mut fraction = 1.0f32;
            // The walker's own fixtures are exactly those without the ground's category bit 1;
            // -1 ignores them, returning the fraction keeps the closest hit.
            let mut callback = |body: b2::BodyHandle,
                                _: b2::FixtureHandle,
                                _: &b2::Vec2,
                                _: &b2::Vec2,
                                hit: f32| {
                if walker_bodies.contains(&body) {
                    return -1.0;
                }
                fraction = hit;
                hit
            };
            sim.world.ray_cast(&mut callback, &pos, &end);
            f64::from(fraction)
        });
        let joint_state = |index: usize| {
            let joint = sim.revolute(joints[index]);
            (
                f64::from(joint.joint_angle()),
                f64::from(joint.joint_speed()),
            )
        };
        let (hip0, knee0, hip1, knee1) = (
            joint_state(0),
            joint_state(1),
            joint_state(2),
            joint_state(3),
        );
        let contacts = sim.contacts();
        let mut state = [0.0f64; 24];
        state[..14].copy_from_slice(&[
            f64::from(angle),
            2.0 * f64::from(angular_velocity) / FPS,
            0.3 * f64::from(vel.x) * (VIEWPORT_W / SCALE) / FPS,
            0.3 * f64::from(vel.y) * (VIEWPORT_H / SCALE) / FPS,
            hip0.0,
            hip0.1 / SPEED_HIP,
            knee0.0 + 1.0,
            knee0.1 / SPEED_KNEE,
            f64::from(u8::from(contacts.legs[0])),
            hip1.0,
            hip1.1 / SPEED_HIP,
            knee1.0 + 1.0,
            knee1.1 / SPEED_KNEE,
            f64::from(u8::from(contacts.legs[1])),
        ]);
        state[14..].copy_from_slice(&lidar);

        let x = f64::from(pos.x);
        // Moving forward is rewarded (300 on reaching the far end); so is keeping the head level.
        let shaping = 130.0 * x / SCALE - 5.0 * state[0].abs();
        let reward = walk.prev_shaping.map_or(0.0, |previous| shaping - previous);
        walk.prev_shaping = Some(shaping);
        // The torque cost meets a float32 action, so from here on the reward is float32, as there.
        let torque_cost = (0.00035 * MOTORS_TORQUE) as f32;
        let mut reward = action
            .iter()
            .fold(reward as f32, |r, a| r - torque_cost * a.abs().min(1.0))
            as f64;
        let mut terminated = false;
        if contacts.hull || x < 0.0 {
            reward = -100.0;
            terminated = true;
        }
        if x > (TERRAIN_LENGTH as i64 - TERRAIN_GRASS) as f64 * TERRAIN_STEP {
            terminated = true;
        }
        Ok(Step {
            obs: state.map(|v| v as f32).to_vec(),
            reward,
            terminated,
            truncated: false,
        })
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Phase {
    StayOnOneLeg,
    PutOtherDown,
    PushOff,
}

/// `BipedalWalkerHeuristics` of bipedal_walker.py: a gait state machine with PD targets per joint.
pub(super) struct Heuristic {
    phase: Phase,
    moving_leg: usize,
    supporting_knee_angle: f64,
}

const SPEED: f64 = 0.29;
const SUPPORT_KNEE_ANGLE: f64 = 0.1;

impl Default for Heuristic {
    fn default() -> Self {
        Heuristic {
            phase: Phase::StayOnOneLeg,
            moving_leg: 0,
            supporting_knee_angle: SUPPORT_KNEE_ANGLE,
        }
    }
}

impl Controller for Heuristic {
    fn act(&mut self, obs: &[f32]) -> OwnedAction {
        let s: Vec<f64> = obs.iter().map(|&v| f64::from(v)).collect();
        let moving = self.moving_leg;
        let supporting = 1 - moving;
        let moving_base = 4 + 5 * moving;
        let supporting_base = 4 + 5 * supporting;
        let mut hip_targ: [Option<f64>; 2] = [None, None];
        let mut knee_targ: [Option<f64>; 2] = [None, None];
        if self.phase == Phase::StayOnOneLeg {
            hip_targ[moving] = Some(1.1);
            knee_targ[moving] = Some(-0.6);
            self.supporting_knee_angle += 0.03;
            if s[2] > SPEED {
                self.supporting_knee_angle += 0.03;
            }
            self.supporting_knee_angle = self.supporting_knee_angle.min(SUPPORT_KNEE_ANGLE);
            knee_targ[supporting] = Some(self.supporting_knee_angle);
            // The supporting leg is behind.
            if s[supporting_base] < 0.10 {
                self.phase = Phase::PutOtherDown;
            }
        }
        if self.phase == Phase::PutOtherDown {
            hip_targ[moving] = Some(0.1);
            knee_targ[moving] = Some(SUPPORT_KNEE_ANGLE);
            knee_targ[supporting] = Some(self.supporting_knee_angle);
            if s[moving_base + 4] != 0.0 {
                self.phase = Phase::PushOff;
                self.supporting_knee_angle = s[moving_base + 2].min(SUPPORT_KNEE_ANGLE);
            }
        }
        if self.phase == Phase::PushOff {
            knee_targ[moving] = Some(self.supporting_knee_angle);
            knee_targ[supporting] = Some(1.0);
            if s[supporting_base + 2] > 0.88 || s[2] > 1.2 * SPEED {
                self.phase = Phase::StayOnOneLeg;
                self.moving_leg = supporting;
            }
        }
        // Python tests the targets for truth, so a target of exactly 0 counts as none.
        let target = |t: Option<f64>| t.filter(|&v| v != 0.0);
        let mut hip_todo = [0.0f64; 2];
        let mut knee_todo = [0.0f64; 2];
        for leg in 0..2 {
            let base = 4 + 5 * leg;
            if let Some(t) = target(hip_targ[leg]) {
                hip_todo[leg] = 0.9 * (t - s[base]) - 0.25 * s[base + 1];
            }
            if let Some(t) = target(knee_targ[leg]) {
                knee_todo[leg] = 4.0 * (t - s[base + 2]) - 0.25 * s[base + 3];
            }
            // PID to keep the head straight, and vertical speed damped against oscillation.
            hip_todo[leg] -= 0.9 * (0.0 - s[0]) - 1.5 * s[1];
            knee_todo[leg] -= 15.0 * s[3];
        }
        OwnedAction::Continuous(
            [hip_todo[0], knee_todo[0], hip_todo[1], knee_todo[1]]
                .map(|v| (0.5 * v).clamp(-1.0, 1.0) as f32)
                .to_vec(),
        )
    }
}
