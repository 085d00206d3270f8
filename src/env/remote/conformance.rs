//! `cp-ppo env check HOST:PORT`: checks an env server against docs/ENV_PROTOCOL.md with the
//! service's own client, so that a server written in any language can be proven before it is
//! registered. Each check is one line of the report; the command fails when any check fails.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::wire::{self, Autoreset, FrameWriter, kind};
use super::{KnownEnv, Registration, RemoteVec};
use crate::env::{Action, OwnedAction};

/// One check and how it went.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    pub name: &'static str,
    /// None: passed; else what was wrong.
    pub failure: Option<String>,
}

/// Runs every check against the server at `addresses`; `steps` vector steps of random actions.
pub fn check(addresses: &[SocketAddr], num_envs: usize, steps: usize) -> Vec<Check> {
    let timeout = super::DEFAULT_TIMEOUT;
    let mut checks = Vec::new();
    let mut record = |name: &'static str, outcome: Result<(), String>| {
        checks.push(Check {
            name,
            failure: outcome.err(),
        });
    };
    // A server that declares no time limit is checked with one of 1000 steps.
    let registration = super::probe(addresses, timeout)
        .map_err(|(_, m)| m)
        .and_then(|spec| {
            let limit = (spec.max_episode_steps == 0).then_some(1000);
            Registration::from_spec("conformance", "", spec, limit, timeout)
        });
    record(
        "handshake: HELLO for no envs answers a version-1 SPEC of supported spaces",
        registration.as_ref().map(drop).map_err(Clone::clone),
    );
    let Ok(registration) = registration else {
        return checks;
    };
    let known = Arc::new(KnownEnv::new(registration, addresses.to_vec()));
    record(
        "vector: HELLO for N envs answers the same SPEC, reset with seeds gives finite observations",
        RemoteVec::connect(known.clone(), num_envs)
            .and_then(|mut envs| {
                let which: Vec<_> = (0..num_envs).map(|i| (i, Some(i as u64))).collect();
                envs.reset(&which).map(drop)
            })
            .map_err(|e| e.to_string()),
    );
    record(
        "seeding: the same seed gives the same first observation, on one connection and on two",
        same_seed_same_start(&known),
    );
    record(
        "stepping: random actions with autoreset give well-formed, finite STEPPED frames",
        random_steps(&known, num_envs, steps),
    );
    record(
        "autoreset 0: an env steps on past the time limit without being reset",
        step_past_the_limit(&known),
    );
    record(
        "refusals: a wrong version gets ERROR version, a wrong magic, an unknown kind and a \
         short STEP get ERROR bad_frame",
        refusals(addresses, &known, timeout),
    );
    record(
        "heartbeat and close: PING echoes its nonce, CLOSE answers CLOSED",
        ping_and_close(addresses, timeout),
    );
    record(
        "the server still serves after all of the above",
        super::probe(addresses, timeout)
            .map(drop)
            .map_err(|(_, m)| m),
    );
    checks
}

fn same_seed_same_start(known: &Arc<KnownEnv>) -> Result<(), String> {
    let first_obs = |seed| {
        let mut envs = RemoteVec::connect(known.clone(), 1).map_err(|e| e.to_string())?;
        let a = envs.reset(&[(0, Some(seed))]).map_err(|e| e.to_string())?;
        let b = envs.reset(&[(0, Some(seed))]).map_err(|e| e.to_string())?;
        if bits(&a) != bits(&b) {
            return Err(format!("reset(seed={seed}) twice gave {a:?} and {b:?}"));
        }
        Ok(a)
    };
    let (one, two) = (first_obs(7)?, first_obs(7)?);
    if bits(&one) != bits(&two) {
        return Err(format!(
            "reset(seed=7) on two connections gave {one:?} and {two:?}"
        ));
    }
    Ok(())
}

fn bits(values: &[f32]) -> Vec<u32> {
    values.iter().map(|v| v.to_bits()).collect()
}

fn random_steps(known: &Arc<KnownEnv>, num_envs: usize, steps: usize) -> Result<(), String> {
    let mut envs = RemoteVec::connect(known.clone(), num_envs).map_err(|e| e.to_string())?;
    drive(&mut envs, 100, |done| done < steps).map(drop)
}

/// Steps every env of `envs` with random actions (drawn before the first step) as a training
/// run's rollouts do: autoreset, and the service's time limit. Env `i` is reset with seed
/// `seed + i` first; it goes on while `more(vector steps done)`. The vector steps done.
fn drive(
    envs: &mut RemoteVec,
    seed: u64,
    mut more: impl FnMut(usize) -> bool,
) -> Result<usize, String> {
    let n = envs.num_envs();
    let which: Vec<_> = (0..n).map(|i| (i, Some(seed + i as u64))).collect();
    envs.reset(&which).map_err(|e| e.to_string())?;
    let registration = envs.registration();
    let space = registration.action_space();
    let limit = registration.max_episode_steps;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    const POOL_STEPS: usize = 1024;
    let pool: Vec<OwnedAction> = (0..n * POOL_STEPS)
        .map(|_| space.sample(&mut rng))
        .collect();
    let mut lengths = vec![0usize; n];
    let mut autoreset = vec![Autoreset::IfDone; n];
    let mut done = 0;
    while more(done) {
        let offset = (done % POOL_STEPS) * n;
        let actions: Vec<Action<'_>> = pool[offset..offset + n]
            .iter()
            .map(OwnedAction::as_action)
            .collect();
        for (mode, &length) in autoreset.iter_mut().zip(&lengths) {
            *mode = if length + 1 >= limit {
                Autoreset::Always
            } else {
                Autoreset::IfDone
            };
        }
        let step = envs.step(&actions, &autoreset).map_err(|e| e.to_string())?;
        for (length, last) in lengths.iter_mut().zip(&step.final_obs) {
            *length = if last.is_some() { 0 } else { *length + 1 };
        }
        done += 1;
    }
    Ok(done)
}

fn step_past_the_limit(known: &Arc<KnownEnv>) -> Result<(), String> {
    let mut envs = RemoteVec::connect(known.clone(), 1).map_err(|e| e.to_string())?;
    envs.reset(&[(0, Some(3))]).map_err(|e| e.to_string())?;
    let space = known.registration.action_space();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..known.registration.max_episode_steps.min(2000) + 5 {
        let action = space.sample(&mut rng);
        let step = envs
            .step(&[action.as_action()], &[Autoreset::Never])
            .map_err(|e| e.to_string())?;
        if step.terminated[0] {
            // A terminating env ends before the limit; nothing more to see here.
            return Ok(());
        }
    }
    Ok(())
}

/// A raw connection for frames the client proper never sends.
struct Raw {
    stream: TcpStream,
}

impl Raw {
    fn open(addresses: &[SocketAddr], timeout: Duration) -> Result<Raw, String> {
        let stream = TcpStream::connect(addresses).map_err(|e| e.to_string())?;
        stream
            .set_read_timeout(Some(timeout))
            .map_err(|e| e.to_string())?;
        Ok(Raw { stream })
    }

    fn send(&mut self, frame: &[u8]) -> Result<(), String> {
        self.stream.write_all(frame).map_err(|e| e.to_string())
    }

    /// The next frame's kind and payload.
    fn receive(&mut self) -> Result<(u8, Vec<u8>), String> {
        let mut header = [0u8; 4];
        self.stream
            .read_exact(&mut header)
            .map_err(|e| format!("no reply frame: {e}"))?;
        let length = u32::from_le_bytes(header) as usize;
        if length == 0 || length > 1 << 26 {
            return Err(format!("a reply frame of {length} bytes"));
        }
        let mut body = vec![0u8; length];
        self.stream
            .read_exact(&mut body)
            .map_err(|e| format!("a cut reply frame: {e}"))?;
        let payload = body.split_off(1);
        Ok((body[0], payload))
    }

    /// Sends `frame` and expects an ERROR of `code`.
    fn refused_with(&mut self, frame: &[u8], code: u16, what: &str) -> Result<(), String> {
        self.send(frame)?;
        let (reply, payload) = self.receive().map_err(|e| format!("{what}: {e}"))?;
        let got = (reply == kind::ERROR && payload.len() >= 2)
            .then(|| u16::from_le_bytes([payload[0], payload[1]]));
        if got == Some(code) {
            Ok(())
        } else {
            Err(format!(
                "{what}: expected ERROR code {code}, got a frame of kind {reply:#04x} ({got:?})"
            ))
        }
    }
}

fn hello_with(magic: &[u8; 8], version: u16, num_envs: u32) -> Vec<u8> {
    let mut frame = FrameWriter::new(kind::HELLO);
    frame.raw(magic).u16(version).u32(num_envs);
    frame.finish()
}

fn refusals(addresses: &[SocketAddr], known: &KnownEnv, timeout: Duration) -> Result<(), String> {
    Raw::open(addresses, timeout)?.refused_with(
        &hello_with(wire::MAGIC, 999, 1),
        2,
        "HELLO version 999",
    )?;
    Raw::open(addresses, timeout)?.refused_with(
        &hello_with(b"NOTCPPO\0", wire::VERSION, 1),
        1,
        "a wrong magic",
    )?;
    let handshaken = || -> Result<Raw, String> {
        let mut raw = Raw::open(addresses, timeout)?;
        raw.send(&wire::hello(1))?;
        let (reply, _) = raw.receive()?;
        if reply != kind::SPEC {
            return Err(format!("HELLO answered a frame of kind {reply:#04x}"));
        }
        let mut reset = FrameWriter::new(kind::RESET);
        reset.u32(1).u32(0).u8(1).u64(0);
        raw.send(&reset.finish())?;
        match raw.receive()? {
            (kind::OBS, _) => Ok(raw),
            (other, _) => Err(format!("RESET answered a frame of kind {other:#04x}")),
        }
    };
    handshaken()?.refused_with(&FrameWriter::new(0x42).finish(), 1, "an unknown kind")?;
    // A STEP one byte short of one env's action and autoreset byte.
    let action_bytes = match known.registration.action_space {
        wire::WireSpace::Discrete { .. } => 8,
        ref space => 4 * space.wire_len(),
    };
    let mut short = FrameWriter::new(kind::STEP);
    short.raw(&vec![0u8; action_bytes]);
    handshaken()?.refused_with(&short.finish(), 1, "a STEP without its autoreset byte")
}

fn ping_and_close(addresses: &[SocketAddr], timeout: Duration) -> Result<(), String> {
    let mut raw = Raw::open(addresses, timeout)?;
    raw.send(&wire::hello(1))?;
    raw.receive()?;
    let nonce: u64 = rand::rng().random();
    let mut ping = FrameWriter::new(kind::PING);
    ping.u64(nonce);
    raw.send(&ping.finish())?;
    match raw.receive()? {
        (kind::PONG, payload) if payload == nonce.to_le_bytes() => {}
        (other, payload) => {
            return Err(format!(
                "PING answered kind {other:#04x} with {payload:?}, not PONG {nonce}"
            ));
        }
    }
    raw.send(&FrameWriter::new(kind::CLOSE).finish())?;
    match raw.receive()? {
        (kind::CLOSED, payload) if payload.is_empty() => Ok(()),
        (other, _) => Err(format!("CLOSE answered kind {other:#04x}, not CLOSED")),
    }
}

/// Env steps per second through the protocol: `num_envs` envs of the server stepped for
/// `duration` with random actions, as a training run's rollouts step them.
pub fn bench(known: Arc<KnownEnv>, num_envs: usize, duration: Duration) -> Result<f64, String> {
    let mut envs = RemoteVec::connect(known, num_envs).map_err(|e| e.to_string())?;
    let started = Instant::now();
    let steps = drive(&mut envs, 0, |_| started.elapsed() < duration)?;
    Ok((steps * num_envs) as f64 / started.elapsed().as_secs_f64())
}
