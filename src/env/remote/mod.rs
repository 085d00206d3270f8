//! A user's environment behind the env-server protocol (docs/ENV_PROTOCOL.md): the service is
//! the protocol's client and drives N copies of the env over one connection, where a native
//! vector env would be.
//!
//! Registered envs live in a process-wide catalog, as Gymnasium's `gymnasium.register` keeps
//! its ids: the store is their truth, and the service and the workers put a registration in the
//! catalog (after checking its address against their allow-list) before anything names it.
//! `env::make_with`, `env::describe` and `VecEnv::new` then find it by name.

mod allow;
pub mod conformance;
mod connection;
pub mod wire;

pub use allow::AddressPolicy;

use std::collections::{HashMap, HashSet};
use std::net::SocketAddr;
use std::sync::{Arc, LazyLock, Mutex, RwLock};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::{Action, Env, EnvError, Space, Step};
use connection::Connection;
use wire::{Autoreset, FrameWriter, Spec, WireSpace, kind};

/// Most observation values of one env (a 1024 x 1024 image): beyond it registration refuses.
pub const MAX_OBSERVATION_VALUES: usize = 1 << 20;
/// Most action values of one env.
pub const MAX_ACTION_VALUES: usize = 1 << 16;
/// Largest Discrete space: its index travels as an f32 observation, exact up to 2^24.
pub const MAX_DISCRETE: u64 = 1 << 24;
/// Each reply must come within this unless the registration says otherwise.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(30);

/// What went wrong with a remote env, for tests and for the job's record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RemoteFault {
    /// No connection could be made.
    Unreachable,
    /// No reply within the timeout.
    Timeout,
    /// The server closed the connection or it broke.
    Closed,
    /// A frame that is not the protocol's: wrong kind, size, version, an oversize frame.
    Protocol,
    /// The server answered with an ERROR frame (the env raised, or it refused the request).
    Server,
    /// A well-formed frame with values the service refuses: NaN, infinity, an index out of range.
    BadData,
    /// The env's spaces are not ones the service supports, or not the registered ones.
    Unsupported,
}

/// A registered remote env, as stored: where it is and what it serves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Registration {
    /// The name jobs use.
    pub name: String,
    /// `host:port` of the env server.
    pub address: String,
    /// The env's own name and version, as its server reported them.
    pub env_name: String,
    pub env_version: String,
    pub observation_space: WireSpace,
    pub action_space: WireSpace,
    /// Where the service truncates an episode in training (the server's env has no TimeLimit).
    pub max_episode_steps: usize,
    /// Each reply must come within this many seconds.
    pub timeout_seconds: f64,
}

impl Registration {
    /// The registration of the env a SPEC describes, or why the service cannot train on it.
    pub fn from_spec(
        name: &str,
        address: &str,
        spec: Spec,
        max_episode_steps: Option<usize>,
        timeout: Duration,
    ) -> Result<Registration, String> {
        check_observation_space(&spec.observation)?;
        check_action_space(&spec.action)?;
        let max_episode_steps = match (max_episode_steps, spec.max_episode_steps) {
            (Some(steps), _) if steps > 0 => steps,
            (Some(_), _) => return Err("max_episode_steps must be at least 1".into()),
            (None, 0) => {
                return Err(format!(
                    "{} declares no max_episode_steps: give one in the registration (the \
                     service truncates episodes itself)",
                    spec.env_name
                ));
            }
            (None, steps) => steps as usize,
        };
        Ok(Registration {
            name: name.to_owned(),
            address: address.to_owned(),
            env_name: spec.env_name,
            env_version: spec.env_version,
            observation_space: spec.observation,
            action_space: spec.action,
            max_episode_steps,
            timeout_seconds: timeout.as_secs_f64(),
        })
    }

    /// The observation space the agent sees: a Box of the flattened values, or a one-hot Box
    /// for a Discrete observation.
    pub fn observation_space(&self) -> Space {
        match &self.observation_space {
            WireSpace::Discrete { n } => Space::Box {
                low: vec![0.0; *n as usize],
                high: vec![1.0; *n as usize],
            },
            WireSpace::Box { low, high, .. } => Space::Box {
                low: low.iter().map(|&v| v as f32).collect(),
                high: high.iter().map(|&v| v as f32).collect(),
            },
            WireSpace::Unsupported { .. } => Space::Box {
                low: Vec::new(),
                high: Vec::new(),
            },
        }
    }

    /// The action space the policy acts in.
    pub fn action_space(&self) -> Space {
        match &self.action_space {
            WireSpace::Discrete { n } => Space::Discrete { n: *n as usize },
            WireSpace::Box { low, high, .. } => Space::Box {
                low: low.iter().map(|&v| v as f32).collect(),
                high: high.iter().map(|&v| v as f32).collect(),
            },
            WireSpace::Unsupported { .. } => Space::Discrete { n: 0 },
        }
    }

    fn timeout(&self) -> Duration {
        Duration::from_secs_f64(self.timeout_seconds)
    }
}

const SUPPORTED: &str = "supported: Box or Discrete observations, Box or Discrete actions";

fn check_observation_space(space: &WireSpace) -> Result<(), String> {
    match space {
        WireSpace::Unsupported { description } => Err(format!(
            "the observation space {description} is not supported ({SUPPORTED})"
        )),
        WireSpace::Discrete { n } if *n > MAX_DISCRETE => Err(format!(
            "a Discrete observation space of {n} values is more than the {MAX_DISCRETE} supported"
        )),
        WireSpace::Discrete { n } if *n as usize > MAX_OBSERVATION_VALUES => Err(format!(
            "a Discrete observation space of {n} values one-hot encodes to more than \
             {MAX_OBSERVATION_VALUES} inputs"
        )),
        WireSpace::Box { shape, .. } if space.wire_len() > MAX_OBSERVATION_VALUES => Err(format!(
            "an observation of shape {shape:?} has more than {MAX_OBSERVATION_VALUES} values"
        )),
        WireSpace::Box { shape, .. } if space.wire_len() == 0 => {
            Err(format!("an observation of shape {shape:?} has no values"))
        }
        _ => Ok(()),
    }
}

fn check_action_space(space: &WireSpace) -> Result<(), String> {
    match space {
        WireSpace::Unsupported { description } => Err(format!(
            "the action space {description} is not supported ({SUPPORTED})"
        )),
        WireSpace::Discrete { n } if *n > MAX_DISCRETE => Err(format!(
            "a Discrete action space of {n} actions is more than the {MAX_DISCRETE} supported"
        )),
        WireSpace::Box { shape, .. }
            if space.wire_len() == 0 || space.wire_len() > MAX_ACTION_VALUES =>
        {
            Err(format!(
                "an action of shape {shape:?} must have 1 to {MAX_ACTION_VALUES} values"
            ))
        }
        WireSpace::Box { low, high, .. }
            if low.iter().chain(high).any(|v| !v.is_finite())
                || low.iter().zip(high).any(|(l, h)| l > h) =>
        {
            Err(
                "a Box action space needs finite bounds with low <= high (the policy's actions \
                 are clipped into them)"
                    .into(),
            )
        }
        _ => Ok(()),
    }
}

/// A registration in this process's catalog, with the socket addresses its name resolved to
/// when it was checked against the allow-list (so a later DNS answer cannot move it).
#[derive(Debug, Clone)]
pub struct KnownEnv {
    pub registration: Registration,
    pub addresses: Vec<SocketAddr>,
    /// The interned name, for errors and `Env::id`.
    id: &'static str,
}

impl KnownEnv {
    /// A registration reachable at `addresses` (checked by the caller), outside the catalog.
    pub fn new(registration: Registration, addresses: Vec<SocketAddr>) -> KnownEnv {
        KnownEnv {
            id: intern(&registration.name),
            registration,
            addresses,
        }
    }

    /// The registered name, interned.
    pub fn id(&self) -> &'static str {
        self.id
    }
}

static CATALOG: LazyLock<RwLock<HashMap<String, Arc<KnownEnv>>>> =
    LazyLock::new(|| RwLock::new(HashMap::new()));

/// Puts `registration` in this process's catalog (replacing one of the same name), reachable at
/// `addresses`, which the caller checked against its allow-list.
pub fn register(registration: Registration, addresses: Vec<SocketAddr>) {
    let known = Arc::new(KnownEnv::new(registration, addresses));
    let mut catalog = CATALOG.write().unwrap_or_else(|p| p.into_inner());
    catalog.insert(known.registration.name.clone(), known);
}

/// Takes `name` out of this process's catalog.
pub fn unregister(name: &str) {
    let mut catalog = CATALOG.write().unwrap_or_else(|p| p.into_inner());
    catalog.remove(name);
}

/// The registered env of that name in this process's catalog.
pub fn lookup(name: &str) -> Option<Arc<KnownEnv>> {
    let catalog = CATALOG.read().unwrap_or_else(|p| p.into_inner());
    catalog.get(name).cloned()
}

/// Names are interned so that a remote env has the `&'static str` id every env has; the set is
/// bounded by the names ever registered in this process.
fn intern(name: &str) -> &'static str {
    static NAMES: LazyLock<Mutex<HashSet<&'static str>>> =
        LazyLock::new(|| Mutex::new(HashSet::new()));
    let mut names = NAMES.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(&id) = names.get(name) {
        return id;
    }
    let id: &'static str = Box::leak(name.to_owned().into_boxed_str());
    names.insert(id);
    id
}

/// Connects to the env server at `addresses` and reads its SPEC (a HELLO for no envs):
/// what registration stores.
pub fn probe(addresses: &[SocketAddr], timeout: Duration) -> Result<Spec, (RemoteFault, String)> {
    hello(&Connection::open(addresses, timeout)?, 0)
}

/// The HELLO for `num_envs` envs, and the SPEC it is answered with, in this client's version.
fn hello(connection: &Connection, num_envs: usize) -> Result<Spec, (RemoteFault, String)> {
    let spec = connection.request(&wire::hello(num_envs as u32), kind::SPEC, |reader| {
        wire::spec(reader.rest()).map_err(|e| (RemoteFault::Protocol, e.to_string()))
    })?;
    if spec.version != wire::VERSION {
        return Err((
            RemoteFault::Unsupported,
            format!(
                "the env server answered protocol version {}, this service speaks {}",
                spec.version,
                wire::VERSION
            ),
        ));
    }
    Ok(spec)
}

/// `num_envs` copies of a remote env on one connection, stepped in lock step.
pub struct RemoteVec {
    env: Arc<KnownEnv>,
    connection: Connection,
    num_envs: usize,
    /// Values of one observation on the wire (1 for a Discrete index).
    wire_obs: usize,
    /// Values of one observation as the agent sees it (n for a one-hot Discrete).
    obs_dim: usize,
    /// Whether every env has been reset at least once (the server refuses a STEP before).
    reset_done: Vec<bool>,
}

/// What one STEP of every env returned, observations as the agent sees them.
pub struct RemoteStep {
    /// After the step; the first observation of the new episode for an env that was reset.
    pub obs: Vec<f32>,
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    /// The env truncated the episode itself (the service's own time limit is apart).
    pub env_truncated: Vec<bool>,
    /// For an env reset after the step, its last observation before the reset.
    pub final_obs: Vec<Option<Vec<f32>>>,
}

impl RemoteVec {
    /// Opens a connection for `num_envs` envs of `env` and checks that the server still serves
    /// the registered spaces.
    pub fn connect(env: Arc<KnownEnv>, num_envs: usize) -> Result<RemoteVec, EnvError> {
        let fail = |(fault, message): (RemoteFault, String)| remote_error(env.id, fault, message);
        let registration = &env.registration;
        let connection = Connection::open(&env.addresses, registration.timeout()).map_err(fail)?;
        let spec = hello(&connection, num_envs).map_err(fail)?;
        if spec.observation != registration.observation_space
            || spec.action != registration.action_space
        {
            return Err(fail((
                RemoteFault::Unsupported,
                format!(
                    "the env server at {} now serves {} with other spaces than were registered; \
                     register it again under a new name",
                    registration.address, spec.env_name
                ),
            )));
        }
        let wire_obs = registration.observation_space.wire_len();
        let obs_dim = registration.observation_space().dim();
        // The largest reply: a STEPPED with every env reset, or an OBS of every env.
        let step_reply = num_envs * (2 * wire_obs * 4 + 8 + 1);
        connection.limit_frames(step_reply + (64 << 10));
        Ok(RemoteVec {
            env,
            connection,
            num_envs,
            wire_obs,
            obs_dim,
            reset_done: vec![false; num_envs],
        })
    }

    pub fn id(&self) -> &'static str {
        self.env.id
    }

    pub fn registration(&self) -> &Registration {
        &self.env.registration
    }

    pub fn num_envs(&self) -> usize {
        self.num_envs
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    fn fail(&self, fault: RemoteFault, message: String) -> EnvError {
        remote_error(self.env.id, fault, message)
    }

    /// Resets the envs named, each with its seed (None continues its stream); their
    /// observations, flat, in that order.
    pub fn reset(&mut self, which: &[(usize, Option<u64>)]) -> Result<Vec<f32>, EnvError> {
        let mut frame = FrameWriter::new(kind::RESET);
        frame.u32(which.len() as u32);
        for &(index, seed) in which {
            frame
                .u32(index as u32)
                .u8(seed.is_some() as u8)
                .u64(seed.unwrap_or(0));
        }
        let mut wire_obs = vec![0.0f32; which.len() * self.wire_obs];
        self.connection
            .request(&frame.finish(), kind::OBS, |reader| {
                reader.f32s_into(&mut wire_obs).map_err(protocol)?;
                reader.end().map_err(protocol)
            })
            .map_err(|(fault, message)| self.fail(fault, message))?;
        for &(index, _) in which {
            self.reset_done[index] = true;
        }
        self.agent_obs(&wire_obs)
    }

    /// Steps every env with its action; `autoreset[i]` says whether env i is reset after.
    /// Continuous actions are clipped into the action space's bounds first.
    pub fn step(
        &mut self,
        actions: &[Action<'_>],
        autoreset: &[Autoreset],
    ) -> Result<RemoteStep, EnvError> {
        let n = self.num_envs;
        if let Some(index) = self.reset_done.iter().position(|done| !done) {
            return Err(EnvError::ResetNeeded {
                env: self.env.id,
                operation: if index == 0 {
                    "step"
                } else {
                    "step (some envs)"
                },
            });
        }
        let mut frame = FrameWriter::new(kind::STEP);
        match &self.env.registration.action_space {
            WireSpace::Box { low, high, .. } => {
                let mut clipped = Vec::with_capacity(n * low.len());
                for action in actions {
                    let Action::Continuous(values) = action else {
                        return Err(self.fail(
                            RemoteFault::BadData,
                            "a discrete action for a Box action space".into(),
                        ));
                    };
                    clipped.extend(
                        values
                            .iter()
                            .zip(low.iter().zip(high))
                            .map(|(&v, (&l, &h))| v.clamp(l as f32, h as f32)),
                    );
                }
                frame.f32s(&clipped);
            }
            _ => {
                let indices = actions
                    .iter()
                    .map(|action| match action {
                        Action::Discrete(index) => Ok(*index as i64),
                        Action::Continuous(_) => Err(self.fail(
                            RemoteFault::BadData,
                            "a continuous action for a Discrete action space".into(),
                        )),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                frame.i64s(indices);
            }
        }
        for &mode in autoreset {
            frame.u8(mode as u8);
        }
        let wire_obs = self.wire_obs;
        let parsed = self
            .connection
            .request(&frame.finish(), kind::STEPPED, |reader| {
                let mut obs = vec![0.0f32; n * wire_obs];
                reader.f32s_into(&mut obs).map_err(protocol)?;
                let rewards = reader.f64s(n).map_err(protocol)?;
                let flags = reader.bytes(n).map_err(protocol)?.to_vec();
                let resets = flags.iter().filter(|&&f| f & 4 != 0).count();
                let mut finals = vec![0.0f32; resets * wire_obs];
                reader.f32s_into(&mut finals).map_err(protocol)?;
                reader.end().map_err(protocol)?;
                Ok((obs, rewards, flags, finals))
            })
            .map_err(|(fault, message)| self.fail(fault, message))?;
        let (obs, rewards, flags, finals) = parsed;
        if let Some(i) = rewards.iter().position(|r| !r.is_finite()) {
            return Err(self.fail(
                RemoteFault::BadData,
                format!("env {i} returned the non-finite reward {}", rewards[i]),
            ));
        }
        let mut final_obs = vec![None; n];
        let mut finals = finals.chunks_exact(wire_obs);
        for (i, (&flag, &mode)) in flags.iter().zip(autoreset).enumerate() {
            let ended = flag & 3 != 0;
            let reset = flag & 4 != 0;
            let asked = match mode {
                Autoreset::Never => false,
                Autoreset::IfDone => ended,
                Autoreset::Always => true,
            };
            if reset != asked {
                return Err(self.fail(
                    RemoteFault::Protocol,
                    format!(
                        "env {i} was {}reset, but the STEP asked otherwise (autoreset {}, flags \
                         {flag:#04b})",
                        if reset { "" } else { "not " },
                        mode as u8
                    ),
                ));
            }
            if reset {
                let last = finals.next().unwrap_or_default();
                final_obs[i] = Some(self.agent_obs(last)?);
            }
        }
        Ok(RemoteStep {
            obs: self.agent_obs(&obs)?,
            rewards,
            terminated: flags.iter().map(|f| f & 1 != 0).collect(),
            env_truncated: flags.iter().map(|f| f & 2 != 0).collect(),
            final_obs,
        })
    }

    /// Wire observations as the agent's: checked finite, a Discrete index one-hot encoded.
    fn agent_obs(&self, wire_obs: &[f32]) -> Result<Vec<f32>, EnvError> {
        if let Some(i) = wire_obs.iter().position(|v| !v.is_finite()) {
            return Err(self.fail(
                RemoteFault::BadData,
                format!(
                    "the observation of env {} has the non-finite value {}",
                    i / self.wire_obs.max(1),
                    wire_obs[i]
                ),
            ));
        }
        let WireSpace::Discrete { n } = self.env.registration.observation_space else {
            return Ok(wire_obs.to_vec());
        };
        let mut one_hot = vec![0.0; wire_obs.len() * n as usize];
        for (row, &index) in wire_obs.iter().enumerate() {
            if index.fract() != 0.0 || index < 0.0 || index as u64 >= n {
                return Err(self.fail(
                    RemoteFault::BadData,
                    format!("env {row} observed the index {index}, outside Discrete({n})"),
                ));
            }
            one_hot[row * n as usize + index as usize] = 1.0;
        }
        Ok(one_hot)
    }
}

fn protocol(e: wire::WireError) -> (RemoteFault, String) {
    (RemoteFault::Protocol, e.to_string())
}

fn remote_error(env: &'static str, fault: RemoteFault, message: String) -> EnvError {
    EnvError::Remote {
        env,
        fault,
        message,
    }
}

/// One remote env, as `gymnasium.make` would return it: the service's time limit applied
/// around an env server's env (which has none of its own).
pub struct RemoteEnv {
    vec: RemoteVec,
    elapsed: Option<usize>,
}

impl RemoteEnv {
    pub fn connect(env: Arc<KnownEnv>) -> Result<RemoteEnv, EnvError> {
        Ok(RemoteEnv {
            vec: RemoteVec::connect(env, 1)?,
            elapsed: None,
        })
    }
}

impl Env for RemoteEnv {
    fn id(&self) -> &'static str {
        self.vec.id()
    }

    fn observation_space(&self) -> Space {
        self.vec.registration().observation_space()
    }

    fn action_space(&self) -> Space {
        self.vec.registration().action_space()
    }

    fn max_episode_steps(&self) -> usize {
        self.vec.registration().max_episode_steps
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f32>, EnvError> {
        let obs = self.vec.reset(&[(0, seed)])?;
        self.elapsed = Some(0);
        Ok(obs)
    }

    fn step(&mut self, action: Action<'_>) -> Result<Step, EnvError> {
        let elapsed = self.elapsed.ok_or(EnvError::ResetNeeded {
            env: self.id(),
            operation: "step",
        })? + 1;
        self.elapsed = Some(elapsed);
        // Stepping on past the limit is allowed (certification continues episodes), as
        // Gymnasium's TimeLimit allows it; the env server has no limit to stop it.
        let mut step = self.vec.step(&[action], &[Autoreset::Never])?;
        Ok(Step {
            obs: std::mem::take(&mut step.obs),
            reward: step.rewards[0],
            terminated: step.terminated[0],
            truncated: step.env_truncated[0] || elapsed >= self.max_episode_steps(),
        })
    }

    fn set_state(&mut self, _state: &[f64]) -> Result<Vec<f32>, EnvError> {
        Err(EnvError::NoSettableState { env: self.id() })
    }

    fn snapshot(&self) -> serde_json::Value {
        serde_json::Value::Null
    }

    fn restore(&mut self, _snapshot: &serde_json::Value) -> Result<(), EnvError> {
        Err(EnvError::BadSnapshot(format!(
            "{} is a remote env, which has no snapshot: its episodes start afresh",
            self.id()
        )))
    }
}

#[cfg(test)]
mod tests {
    use std::io::{Read, Write};
    use std::net::TcpListener;

    use super::*;

    fn discrete(n: u64) -> WireSpace {
        WireSpace::Discrete { n }
    }

    fn spec(observation: WireSpace, action: WireSpace, max_episode_steps: u32) -> Spec {
        Spec {
            version: wire::VERSION,
            env_name: "Toy-v0".into(),
            env_version: "test".into(),
            max_episode_steps,
            observation,
            action,
            max_frame: 1 << 20,
        }
    }

    #[test]
    fn registration_names_what_is_unsupported_and_what_is_supported() {
        let make = |observation, action, steps, limit| {
            Registration::from_spec(
                "toy",
                "127.0.0.1:1",
                spec(observation, action, steps),
                limit,
                DEFAULT_TIMEOUT,
            )
        };
        let dict = WireSpace::Unsupported {
            description: "Dict('a': Discrete(2))".into(),
        };
        let refused = make(dict, discrete(2), 10, None).unwrap_err();
        assert_eq!(
            refused,
            "the observation space Dict('a': Discrete(2)) is not supported (supported: Box or \
             Discrete observations, Box or Discrete actions)"
        );
        let unbounded = WireSpace::Box {
            dtype: "float32".into(),
            shape: vec![1],
            low: vec![f64::NEG_INFINITY],
            high: vec![1.0],
        };
        assert!(
            make(discrete(3), unbounded, 10, None)
                .unwrap_err()
                .contains("finite bounds")
        );
        assert!(
            make(discrete(3), discrete(2), 0, None)
                .unwrap_err()
                .contains("declares no max_episode_steps")
        );
        let registered = make(discrete(3), discrete(2), 0, Some(40)).unwrap();
        assert_eq!(registered.max_episode_steps, 40);
        assert_eq!(
            registered.observation_space(),
            Space::Box {
                low: vec![0.0; 3],
                high: vec![1.0; 3]
            },
            "a Discrete observation is one-hot"
        );
    }

    /// A server that answers each request with the next of `replies`, then closes.
    fn scripted(replies: Vec<Vec<u8>>) -> SocketAddr {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        std::thread::spawn(move || {
            let (mut stream, _) = listener.accept().unwrap();
            for reply in replies {
                let mut header = [0u8; 4];
                if stream.read_exact(&mut header).is_err() {
                    return;
                }
                let mut body = vec![0u8; u32::from_le_bytes(header) as usize];
                stream.read_exact(&mut body).unwrap();
                stream.write_all(&reply).unwrap();
            }
        });
        addr
    }

    fn spec_frame(observation_n: i64, actions_n: i64) -> Vec<u8> {
        let mut frame = FrameWriter::new(kind::SPEC);
        frame
            .u16(wire::VERSION)
            .u16(6)
            .raw(b"Toy-v0")
            .u16(4)
            .raw(b"test")
            .u32(10)
            .u8(0)
            .raw(&observation_n.to_le_bytes())
            .u8(0)
            .raw(&actions_n.to_le_bytes())
            .u32(1 << 20);
        frame.finish()
    }

    fn known(observation_n: u64, addr: SocketAddr) -> Arc<KnownEnv> {
        let registration = Registration::from_spec(
            "toy",
            &addr.to_string(),
            spec(discrete(observation_n), discrete(2), 10),
            None,
            Duration::from_secs(5),
        )
        .unwrap();
        Arc::new(KnownEnv::new(registration, vec![addr]))
    }

    #[test]
    fn a_discrete_observation_arrives_one_hot_and_an_index_outside_it_is_bad_data() {
        let mut obs = FrameWriter::new(kind::OBS);
        obs.f32s(&[2.0]);
        let mut outside = FrameWriter::new(kind::OBS);
        outside.f32s(&[3.0]);
        let addr = scripted(vec![spec_frame(3, 2), obs.finish(), outside.finish()]);
        let mut envs = RemoteVec::connect(known(3, addr), 1).unwrap();
        assert_eq!(envs.reset(&[(0, Some(1))]).unwrap(), vec![0.0, 0.0, 1.0]);
        let e = envs.reset(&[(0, Some(1))]).unwrap_err();
        assert!(
            matches!(&e, EnvError::Remote { fault: RemoteFault::BadData, message, .. }
                if message.contains("outside Discrete(3)")),
            "{e}"
        );
    }

    #[test]
    fn an_error_frame_is_a_server_fault_with_the_servers_words() {
        let mut error = FrameWriter::new(kind::ERROR);
        let text = "env_error: ValueError: the pole fell off";
        error.u16(3).u16(text.len() as u16).raw(text.as_bytes());
        let addr = scripted(vec![spec_frame(3, 2), error.finish()]);
        let mut envs = RemoteVec::connect(known(3, addr), 1).unwrap();
        let e = envs.reset(&[(0, None)]).unwrap_err();
        assert!(
            matches!(
                &e,
                EnvError::Remote {
                    fault: RemoteFault::Server,
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "remote env toy: the server answered with an error (env_error): env_error: \
             ValueError: the pole fell off"
        );
        // The connection is broken for good: no second request goes out, the first failure
        // answers again.
        let again = envs.reset(&[(0, None)]).unwrap_err();
        assert_eq!(again.to_string(), e.to_string());
    }

    #[test]
    fn a_server_whose_spaces_changed_since_registration_is_refused() {
        let addr = scripted(vec![spec_frame(4, 2)]);
        let e = RemoteVec::connect(known(3, addr), 1).err().unwrap();
        assert!(
            matches!(&e, EnvError::Remote { fault: RemoteFault::Unsupported, message, .. }
                if message.contains("other spaces than were registered")),
            "{e}"
        );
    }

    #[test]
    fn a_reset_the_step_did_not_ask_for_is_a_protocol_fault() {
        let mut obs = FrameWriter::new(kind::OBS);
        obs.f32s(&[0.0]);
        // The env was reset (bit 2) though the STEP said autoreset 0.
        let mut stepped = FrameWriter::new(kind::STEPPED);
        stepped
            .f32s(&[1.0])
            .raw(&1.0f64.to_le_bytes())
            .u8(4)
            .f32s(&[2.0]);
        let addr = scripted(vec![spec_frame(3, 2), obs.finish(), stepped.finish()]);
        let mut envs = RemoteVec::connect(known(3, addr), 1).unwrap();
        envs.reset(&[(0, None)]).unwrap();
        let e = envs
            .step(&[Action::Discrete(1)], &[Autoreset::Never])
            .err()
            .unwrap();
        assert!(
            matches!(&e, EnvError::Remote { fault: RemoteFault::Protocol, message, .. }
                if message.contains("was reset, but the STEP asked otherwise")),
            "{e}"
        );
    }
}
