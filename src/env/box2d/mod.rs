//! What LunarLander-v3 and BipedalWalker-v3 share: the Box2D 2.3 world they run on (the C++
//! engine pybox2d wraps, through the `wrapped2d` crate), the contact bookkeeping both do, the
//! random draws, and a snapshot that rebuilds the world by replaying the episode.
//!
//! A Box2D world cannot be written out and read back bit-exactly (contacts, warm-starting impulses
//! and the broad-phase tree are internal), but it is deterministic: the same bodies created in the
//! same order and stepped with the same inputs give the same floats. So a snapshot holds the RNG as
//! it was at the episode's reset plus the actions since, and restoring replays them.

mod bipedal_walker;
mod lunar_lander;

use std::cell::{Cell, Ref, RefMut};
use std::rc::Rc;
use std::sync::Once;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use wrapped2d::b2;
use wrapped2d::dynamics::world::callbacks::ContactAccess;
use wrapped2d::user_data::NoUserData;

use super::time_limit::Dynamics;
use super::{Action, Env, EnvError, EnvOptions, OwnedAction, Space, Step, parse_options};

pub(super) type LunarLander = Recorded<lunar_lander::Lander>;
pub(super) type BipedalWalker = Recorded<bipedal_walker::Walker>;

/// Both envs: `world.Step(1.0 / FPS, 6 * 30, 2 * 30)` with FPS = 50.
const FPS: f64 = 50.0;
const VELOCITY_ITERATIONS: i32 = 6 * 30;
const POSITION_ITERATIONS: i32 = 2 * 30;
/// Both envs scale their pixel-unit geometry by this.
const SCALE: f64 = 30.0;
const VIEWPORT_W: f64 = 600.0;
const VIEWPORT_H: f64 = 400.0;

/// The random draws an env makes, with NumPy's `Generator` methods as names. In training they
/// come from the env's seeded RNG; the fidelity tests feed the very numbers Gymnasium drew.
pub(super) trait Draws {
    /// `np_random.uniform(low, high)` (also `random()`, which is `uniform(0, 1)`).
    fn uniform(&mut self, low: f64, high: f64) -> f64;
    /// `np_random.integers(low, high)`: `high` excluded.
    fn integers(&mut self, low: i64, high: i64) -> i64;
}

impl Draws for ChaCha8Rng {
    fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.random::<f64>()
    }

    fn integers(&mut self, low: i64, high: i64) -> i64 {
        self.random_range(low..high)
    }
}

/// Draws replayed from a Gymnasium run, in call order. A draw outside the asked range, or one
/// too many, means the two envs no longer call their RNG alike; the first such mismatch is kept.
struct RecordedDraws<'a> {
    values: &'a [f64],
    used: usize,
    mismatch: Option<String>,
}

impl RecordedDraws<'_> {
    fn next(&mut self, low: f64, high: f64, call: &str) -> f64 {
        let value = self.values.get(self.used).copied();
        self.used += 1;
        match value {
            Some(v) if (low..=high).contains(&v) => v,
            _ => {
                self.mismatch.get_or_insert_with(|| {
                    format!(
                        "draw {} ({call}({low}, {high})) is {value:?} in the recording",
                        self.used - 1
                    )
                });
                low
            }
        }
    }
}

impl Draws for RecordedDraws<'_> {
    fn uniform(&mut self, low: f64, high: f64) -> f64 {
        self.next(low, high, "uniform")
    }

    fn integers(&mut self, low: i64, high: i64) -> i64 {
        self.next(low as f64, (high - 1) as f64, "integers") as i64
    }
}

/// One Box2D env's own dynamics, driven by `Recorded`.
pub(super) trait Physics: Sized + 'static {
    const ID: &'static str;
    const MAX_EPISODE_STEPS: usize;
    type Options: Default + Clone + Serialize + DeserializeOwned;

    fn new(options: Self::Options) -> Result<Self, EnvError>;
    fn options(&self) -> &Self::Options;
    fn observation_space(&self) -> Space;
    fn action_space(&self) -> Space;
    /// Builds a fresh world from `draws` and returns the observation of Gymnasium's reset (which
    /// is one no-op step).
    fn reset(&mut self, draws: &mut dyn Draws) -> Vec<f32>;
    /// One step; an action outside the space is refused before anything moves.
    fn step(&mut self, action: Action<'_>, draws: &mut dyn Draws) -> Result<Step, EnvError>;
}

/// A Box2D env together with what its snapshot needs to rebuild it: the RNG at the episode's reset
/// and the actions taken since, flattened (a discrete index is stored as one float, exact below
/// 2^24).
pub(super) struct Recorded<P> {
    physics: P,
    episode: Option<Episode>,
}

#[derive(Clone, Serialize, Deserialize)]
struct Episode {
    start: ChaCha8Rng,
    actions: Vec<f32>,
}

impl<P: Physics> Recorded<P> {
    fn replay(&mut self, episode: &Episode) -> Result<(), EnvError> {
        let mut rng = episode.start.clone();
        self.physics.reset(&mut rng);
        let space = self.physics.action_space();
        let width = space.dim();
        let discrete = matches!(space, Space::Discrete { .. });
        for action in episode.actions.chunks(width) {
            let action = if discrete {
                Action::Discrete(action[0] as usize)
            } else {
                Action::Continuous(action)
            };
            self.physics.step(action, &mut rng)?;
        }
        Ok(())
    }
}

/// The snapshot's JSON: options, so that the rebuilt env is the same env, and the episode.
#[derive(Serialize)]
struct RecordedRef<'a, O> {
    options: &'a O,
    episode: &'a Option<Episode>,
}

#[derive(Deserialize)]
struct RecordedOwned<O> {
    options: O,
    episode: Option<Episode>,
}

impl<P: Physics> Serialize for Recorded<P> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        RecordedRef {
            options: self.physics.options(),
            episode: &self.episode,
        }
        .serialize(serializer)
    }
}

impl<'de, P: Physics> Deserialize<'de> for Recorded<P> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let owned = RecordedOwned::<P::Options>::deserialize(deserializer)?;
        let mut env = Recorded {
            physics: P::new(owned.options).map_err(D::Error::custom)?,
            episode: None,
        };
        if let Some(episode) = owned.episode {
            env.replay(&episode).map_err(D::Error::custom)?;
            env.episode = Some(episode);
        }
        Ok(env)
    }
}

impl<P: Physics + Send> Dynamics for Recorded<P> {
    const ID: &'static str = P::ID;
    const MAX_EPISODE_STEPS: usize = P::MAX_EPISODE_STEPS;
    const STATE: &'static [&'static str] = &[];
    type Options = P::Options;

    fn new(options: P::Options) -> Result<Self, EnvError> {
        Ok(Recorded {
            physics: P::new(options)?,
            episode: None,
        })
    }

    fn observation_space(&self) -> Space {
        self.physics.observation_space()
    }

    fn action_space(&self) -> Space {
        self.physics.action_space()
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32> {
        self.episode = Some(Episode {
            start: rng.clone(),
            actions: Vec::new(),
        });
        self.physics.reset(rng)
    }

    fn step(&mut self, action: Action<'_>, rng: &mut ChaCha8Rng) -> Result<Step, EnvError> {
        let step = self.physics.step(action, rng)?;
        if let Some(episode) = &mut self.episode {
            match action {
                Action::Discrete(index) => episode.actions.push(index as f32),
                Action::Continuous(values) => episode.actions.extend_from_slice(values),
            }
        }
        Ok(step)
    }

    fn set_state(&mut self, _: &[f64]) -> Vec<f32> {
        unreachable!("TimeLimit refuses set_state for envs with an empty STATE")
    }
}

/// What a Gymnasium run recorded, played again on our env: the reset observation, every step, and
/// how many of the recorded draws the env used.
#[derive(Debug)]
pub struct DrawReplay {
    /// Observation returned by the reset.
    pub reset_obs: Vec<f32>,
    /// One entry per action.
    pub steps: Vec<Step>,
    /// Draws consumed; equal to the recording's length when both envs drew alike.
    pub draws_used: usize,
}

/// Plays a Box2D env (`LunarLander-v3`, `BipedalWalker-v3`) from the random draws a Gymnasium run
/// made, in order, instead of from its own RNG: terrain, initial force and engine dispersion then
/// match that run's, so its trajectory can be compared step by step.
pub fn replay_with_draws(
    id: &str,
    options: &EnvOptions,
    draws: &[f64],
    actions: &[OwnedAction],
) -> Result<DrawReplay, EnvError> {
    match id {
        lunar_lander::Lander::ID => replay_physics::<lunar_lander::Lander>(options, draws, actions),
        bipedal_walker::Walker::ID => {
            replay_physics::<bipedal_walker::Walker>(options, draws, actions)
        }
        _ => Err(EnvError::UnknownEnv {
            id: id.to_owned(),
            known: [lunar_lander::Lander::ID, bipedal_walker::Walker::ID].join(", "),
        }),
    }
}

fn replay_physics<P: Physics>(
    options: &EnvOptions,
    draws: &[f64],
    actions: &[OwnedAction],
) -> Result<DrawReplay, EnvError> {
    let mut physics = P::new(parse_options(P::ID, options)?)?;
    let mut recorded = RecordedDraws {
        values: draws,
        used: 0,
        mismatch: None,
    };
    let reset_obs = physics.reset(&mut recorded);
    let steps = actions
        .iter()
        .map(|action| physics.step(action.as_action(), &mut recorded))
        .collect::<Result<Vec<_>, _>>()?;
    match recorded.mismatch {
        Some(message) => Err(EnvError::BadDraws {
            env: P::ID,
            message,
        }),
        None => Ok(DrawReplay {
            reset_obs,
            steps,
            draws_used: recorded.used,
        }),
    }
}

/// A scripted policy: an action for each observation.
pub trait Controller {
    /// The action for `obs`.
    fn act(&mut self, obs: &[f32]) -> OwnedAction;
}

/// Gymnasium's own controller for `env` (a fresh one per episode): `heuristic` of
/// lunar_lander.py, discrete or continuous as the env, or `BipedalWalkerHeuristics` of
/// bipedal_walker.py. `None` for the envs Gymnasium ships none for.
pub fn heuristic_controller(env: &dyn Env) -> Option<Box<dyn Controller>> {
    match env.id() {
        lunar_lander::Lander::ID => Some(Box::new(lunar_lander::Heuristic {
            continuous: matches!(env.action_space(), Space::Box { .. }),
        })),
        bipedal_walker::Walker::ID => Some(Box::new(bipedal_walker::Heuristic::default())),
        _ => None,
    }
}

/// What the contact listener saw: Gymnasium's `game_over` (the hull or lander body touched the
/// ground) and each watched leg's `ground_contact`.
#[derive(Clone, Copy, Default)]
struct Contacts {
    hull: bool,
    legs: [bool; 2],
}

/// Gymnasium's `ContactDetector`: BeginContact on the hull sets game over; Begin/EndContact on a
/// watched leg sets/clears its ground contact.
struct ContactWatch {
    hull: b2::BodyHandle,
    legs: [b2::BodyHandle; 2],
    seen: Rc<Cell<Contacts>>,
}

impl ContactWatch {
    fn update(&self, contact: &ContactAccess<NoUserData>, touching: bool) {
        let bodies = [contact.body_a.handle(), contact.body_b.handle()];
        let mut seen = self.seen.get();
        if touching && bodies.contains(&self.hull) {
            seen.hull = true;
        }
        for (leg, flag) in self.legs.iter().zip(&mut seen.legs) {
            if bodies.contains(leg) {
                *flag = touching;
            }
        }
        self.seen.set(seen);
    }
}

impl b2::ContactListener<NoUserData> for ContactWatch {
    fn begin_contact(&mut self, contact: ContactAccess<NoUserData>) {
        self.update(&contact, true);
    }

    fn end_contact(&mut self, contact: ContactAccess<NoUserData>) {
        self.update(&contact, false);
    }
}

/// A Box2D world, the handles of the bodies and joints an env moves and reads (`parts`), and what
/// its contact listener saw.
struct Sim<P> {
    world: b2::World<NoUserData>,
    contacts: Rc<Cell<Contacts>>,
    parts: P,
}

// SAFETY: a Sim owns its C++ world and both ends of the `Rc` (one here, one inside the listener
// that the world owns); `parts` are `Copy` handles, plain indices into this world. No reference
// into either leaves the Sim, so moving a Sim to another thread moves everything that refers to its
// memory at once, and it is never used from two threads at a time. Box2D 2.3 worlds share only
// two pieces of global state: the block allocator's size table, filled by the first allocator ever
// built (done once under `FIRST_WORLD` before any other), and profiling counters (`b2_gjkCalls`,
// `b2_toiCalls`, ...) that stepping increments but nothing reads.
#[allow(unsafe_code)]
unsafe impl<P: Copy> Send for Sim<P> {}

static FIRST_WORLD: Once = Once::new();

impl<P: Copy> Sim<P> {
    /// A world with `gravity` in which `build` creates the bodies, returning the parts to keep and
    /// the hull and two legs whose contacts to watch.
    fn build(
        gravity: f64,
        build: impl FnOnce(&mut Builder) -> (P, b2::BodyHandle, [b2::BodyHandle; 2]),
    ) -> Sim<P> {
        FIRST_WORLD.call_once(|| drop(b2::World::<NoUserData>::new(&vec2(0.0, 0.0))));
        let mut world = b2::World::new(&vec2(0.0, gravity));
        let (parts, hull, legs) = build(&mut Builder(&mut world));
        let contacts = Rc::<Cell<Contacts>>::default();
        // No contact can begin before the first step, so installing the listener after the
        // bodies matches Gymnasium's, installed before them.
        world.set_contact_listener(Box::new(ContactWatch {
            hull,
            legs,
            seen: Rc::clone(&contacts),
        }));
        Sim {
            world,
            contacts,
            parts,
        }
    }

    fn contacts(&self) -> Contacts {
        self.contacts.get()
    }

    fn step(&mut self) {
        self.world
            .step((1.0 / FPS) as f32, VELOCITY_ITERATIONS, POSITION_ITERATIONS);
    }

    fn body(&self, handle: b2::BodyHandle) -> Ref<'_, b2::MetaBody<NoUserData>> {
        self.world.body(handle)
    }

    fn body_mut(&self, handle: b2::BodyHandle) -> RefMut<'_, b2::MetaBody<NoUserData>> {
        self.world.body_mut(handle)
    }

    /// The revolute joint behind `handle` (every joint these envs make is one).
    fn revolute(&self, handle: b2::JointHandle) -> RefMut<'_, b2::RevoluteJoint> {
        RefMut::map(self.world.joint_mut(handle), |joint| match &mut **joint {
            b2::UnknownJoint::Revolute(revolute) => revolute,
            _ => unreachable!("the Box2D envs create revolute joints only"),
        })
    }
}

/// Creates bodies and joints in a world under construction.
struct Builder<'a>(&'a mut b2::World<NoUserData>);

impl Builder<'_> {
    /// A body with one fixture, as pybox2d's `world.CreateDynamicBody(position=, angle=,
    /// fixtures=)` / `CreateStaticBody(fixtures=)` make it.
    fn body(
        &mut self,
        body_type: b2::BodyType,
        position: (f64, f64),
        angle: f64,
        shape: &dyn b2::Shape,
        fixture: &Fixture,
    ) -> b2::BodyHandle {
        let def = b2::BodyDef {
            body_type,
            position: vec2(position.0, position.1),
            angle: angle as f32,
            ..b2::BodyDef::new()
        };
        let handle = self.0.create_body(&def);
        self.fixture(handle, shape, fixture);
        handle
    }

    /// One more fixture on `body`, as pybox2d's `body.CreateFixture(...)`.
    fn fixture(&mut self, body: b2::BodyHandle, shape: &dyn b2::Shape, fixture: &Fixture) {
        self.0
            .body_mut(body)
            .create_fixture(shape, &mut fixture.def());
    }

    /// pybox2d's `revoluteJointDef(bodyA=, bodyB=, localAnchorA=, localAnchorB=, enableMotor=True,
    /// enableLimit=True, ...)`. Given both bodies, pybox2d's constructor also sets the reference
    /// angle to their current angle difference (C++ Box2D leaves it 0), so the joint angle and its
    /// limits count from the pose the bodies were created in.
    fn motor_joint(&mut self, joint: MotorJoint) -> b2::JointHandle {
        let angle = |body| f64::from(self.0.body(body).angle());
        let reference_angle = angle(joint.body_b) - angle(joint.body_a);
        let def = b2::RevoluteJointDef {
            reference_angle: reference_angle as f32,
            local_anchor_a: vec2(joint.anchor_a.0, joint.anchor_a.1),
            local_anchor_b: vec2(joint.anchor_b.0, joint.anchor_b.1),
            enable_motor: true,
            enable_limit: true,
            max_motor_torque: joint.max_torque as f32,
            motor_speed: joint.speed as f32,
            lower_angle: joint.limits.0 as f32,
            upper_angle: joint.limits.1 as f32,
            ..b2::RevoluteJointDef::new(joint.body_a, joint.body_b)
        };
        self.0.create_joint(&def)
    }
}

/// A motorised, limited revolute joint between two bodies.
struct MotorJoint {
    body_a: b2::BodyHandle,
    body_b: b2::BodyHandle,
    anchor_a: (f64, f64),
    anchor_b: (f64, f64),
    max_torque: f64,
    speed: f64,
    limits: (f64, f64),
}

/// pybox2d's `fixtureDef` fields the envs set; the rest keep Box2D's defaults.
#[derive(Clone, Copy)]
struct Fixture {
    density: f64,
    friction: f64,
    restitution: f64,
    category: u16,
    mask: u16,
}

impl Default for Fixture {
    /// b2FixtureDef's defaults.
    fn default() -> Self {
        Fixture {
            density: 0.0,
            friction: 0.2,
            restitution: 0.0,
            category: 0x0001,
            mask: 0xFFFF,
        }
    }
}

impl Fixture {
    fn def(&self) -> b2::FixtureDef {
        b2::FixtureDef {
            density: self.density as f32,
            friction: self.friction as f32,
            restitution: self.restitution as f32,
            filter: b2::Filter {
                category_bits: self.category,
                mask_bits: self.mask,
                group_index: 0,
            },
            ..b2::FixtureDef::new()
        }
    }
}

/// A point computed in float64, as Python computes it, and handed to Box2D's float32.
fn vec2(x: f64, y: f64) -> b2::Vec2 {
    b2::Vec2 {
        x: x as f32,
        y: y as f32,
    }
}

/// pybox2d's `polygonShape(vertices=...)` of pixel-unit points.
fn scaled_polygon(points: &[(f64, f64)]) -> b2::PolygonShape {
    let vertices: Vec<b2::Vec2> = points
        .iter()
        .map(|&(x, y)| vec2(x / SCALE, y / SCALE))
        .collect();
    b2::PolygonShape::new_with(&vertices)
}

/// `np.clip(x, low, high)`.
fn clip(x: f64, low: f64, high: f64) -> f64 {
    x.max(low).min(high)
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use serde_json::json;

    use super::*;
    use crate::env::{make, make_with};

    fn options(value: serde_json::Value) -> EnvOptions {
        value.as_object().cloned().expect("an object")
    }

    fn error_of(id: &str, value: serde_json::Value) -> String {
        make_with(id, &options(value))
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default()
    }

    #[test]
    fn options_outside_gymnasiums_ranges_are_refused_with_the_range() {
        assert_eq!(
            error_of("LunarLander-v3", json!({"wind_power": 25.0})),
            "invalid options for LunarLander-v3: wind_power must be between 0 and 20; got 25"
        );
        assert_eq!(
            error_of("LunarLander-v3", json!({"gravity": -12.0})),
            "invalid options for LunarLander-v3: gravity must be between -12 and 0, both \
             excluded; got -12"
        );
        assert!(
            error_of("LunarLander-v3", json!({"turbulence_power": -0.1}))
                .contains("turbulence_power must be between 0 and 2")
        );
        let unknown = error_of("LunarLander-v3", json!({"wind": true}));
        assert!(unknown.contains("unknown field `wind`"), "{unknown}");
        assert!(unknown.contains("enable_wind"), "{unknown}");
        let wrong_type = error_of("BipedalWalker-v3", json!({"hardcore": "yes"}));
        assert!(wrong_type.contains("invalid type"), "{wrong_type}");
        let classic = error_of("CartPole-v1", json!({"gravity": 9.8}));
        assert!(classic.contains("unknown field `gravity`"), "{classic}");
    }

    #[test]
    fn continuous_lander_takes_two_throttles() {
        let env = make_with("LunarLander-v3", &options(json!({"continuous": true}))).unwrap();
        assert_eq!(
            env.action_space(),
            Space::Box {
                low: vec![-1.0; 2],
                high: vec![1.0; 2]
            }
        );
        assert_eq!(
            make("LunarLander-v3").unwrap().action_space(),
            Space::Discrete { n: 4 }
        );
        assert_eq!(
            make("BipedalWalker-v3").unwrap().observation_space().dim(),
            24
        );
    }

    #[test]
    fn box2d_envs_have_no_settable_state() {
        let mut env = make("BipedalWalker-v3").unwrap();
        env.reset(Some(0)).unwrap();
        assert!(matches!(
            env.set_state(&[0.0; 4]),
            Err(EnvError::NoSettableState {
                env: "BipedalWalker-v3"
            })
        ));
    }

    #[test]
    fn a_snapshot_mid_episode_replays_to_the_same_floats_with_wind_and_throttles() {
        let cases = [
            (
                "LunarLander-v3",
                json!({"continuous": true, "enable_wind": true}),
            ),
            ("BipedalWalker-v3", json!({"hardcore": true})),
        ];
        for (id, env_options) in cases {
            let env_options = options(env_options);
            let mut env = make_with(id, &env_options).unwrap();
            let space = env.action_space();
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            env.reset(Some(11)).unwrap();
            for _ in 0..40 {
                env.step(space.sample(&mut rng).as_action()).unwrap();
            }
            let text = env.snapshot().to_string();
            // Restored into an env made with default options: the snapshot carries its own.
            let mut resumed = make(id).unwrap();
            resumed
                .restore(&serde_json::from_str(&text).unwrap())
                .unwrap();
            assert_eq!(resumed.action_space(), space, "{id}");
            for step in 0..400 {
                let action = space.sample(&mut rng);
                let a = env.step(action.as_action()).unwrap();
                let b = resumed.step(action.as_action()).unwrap();
                assert_eq!(a, b, "{id} step {step}");
                if a.terminated || a.truncated {
                    assert_eq!(
                        env.reset(None).unwrap(),
                        resumed.reset(None).unwrap(),
                        "{id}"
                    );
                }
            }
        }
    }

    /// Mean return of `episodes` episodes of Gymnasium's heuristic controller.
    fn heuristic_mean(id: &str, episodes: u64) -> f64 {
        let mut env = make(id).unwrap();
        let mut total = 0.0;
        for episode in 0..episodes {
            let mut controller = heuristic_controller(env.as_ref()).unwrap();
            let mut obs = env.reset(Some(episode)).unwrap();
            loop {
                let step = env.step(controller.act(&obs).as_action()).unwrap();
                total += step.reward;
                obs = step.obs;
                if step.terminated || step.truncated {
                    break;
                }
            }
        }
        total / episodes as f64
    }

    #[test]
    fn the_heuristic_controllers_land_and_walk() {
        // Gymnasium's own: 252.8 +- 78.9 and 120.6 +- 134.3 over 100 episodes. Random play
        // scores about -180 and -100.
        assert!(heuristic_mean("LunarLander-v3", 20) > 150.0);
        assert!(heuristic_mean("BipedalWalker-v3", 10) > 0.0);
    }

    #[test]
    fn recorded_draws_that_run_out_are_reported() {
        let err = replay_with_draws("LunarLander-v3", &EnvOptions::new(), &[1.0; 5], &[])
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert_eq!(
            err,
            "LunarLander-v3 does not draw like the recording: draw 5 (uniform(0, 6.666666666666667)) \
             is None in the recording"
        );
        assert!(matches!(
            replay_with_draws("CartPole-v1", &EnvOptions::new(), &[], &[]),
            Err(EnvError::UnknownEnv { .. })
        ));
    }
}
