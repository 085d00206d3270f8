//! A small env server in Rust for the service tests: it serves a built-in env over the
//! env-server protocol (docs/ENV_PROTOCOL.md), so that `cargo test` drives remote envs without
//! Python, and it misbehaves on request. (The real one users run is the Python env server,
//! tested with the service by scripts/test_clients.sh.)

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use cp_ppo::env::remote::wire::{self, FrameWriter, Reader, kind};
use cp_ppo::env::{self, Action, Env, Space};

/// How the server misbehaves once it has answered `after` STEPs on a connection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    None,
    /// A NaN in the first observation.
    NanObservation,
    /// An infinite reward.
    InfiniteReward,
    /// A STEPPED frame one observation value short.
    WrongShape,
    /// A frame header announcing 1 GiB.
    Oversize,
    /// No reply, the connection held open.
    Stall,
    /// Every connection closed, and no new one accepted: the server is gone.
    Die,
}

pub struct EnvServer {
    pub addr: SocketAddr,
    stopped: Arc<AtomicBool>,
    /// STEP frames answered, over all connections.
    pub steps: Arc<AtomicUsize>,
}

impl EnvServer {
    /// Serves `id` (a built-in env) on a free loopback port; `fault` after `after` steps.
    pub fn start(id: &'static str, fault: Fault, after: usize) -> EnvServer {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let stopped = Arc::new(AtomicBool::new(false));
        let steps = Arc::new(AtomicUsize::new(0));
        let (stop, count) = (stopped.clone(), steps.clone());
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                if stop.load(Ordering::Relaxed) {
                    return;
                }
                let Ok(stream) = stream else { continue };
                let (stop, count) = (stop.clone(), count.clone());
                std::thread::spawn(move || {
                    let _ = serve(stream, id, fault, after, &stop, &count);
                });
            }
        });
        EnvServer {
            addr,
            stopped,
            steps,
        }
    }

    pub fn address(&self) -> String {
        self.addr.to_string()
    }

    /// Stops accepting and closes every connection at its next frame.
    pub fn kill(&self) {
        self.stopped.store(true, Ordering::Relaxed);
        // Wakes the accept loop so that it sees the flag.
        let _ = TcpStream::connect(self.addr);
    }
}

impl Drop for EnvServer {
    fn drop(&mut self) {
        self.kill();
    }
}

fn read_frame(stream: &mut TcpStream) -> std::io::Result<(u8, Vec<u8>)> {
    let mut header = [0u8; 4];
    stream.read_exact(&mut header)?;
    let mut body = vec![0u8; u32::from_le_bytes(header) as usize];
    stream.read_exact(&mut body)?;
    let payload = body.split_off(1);
    Ok((body[0], payload))
}

fn space(frame: &mut FrameWriter, space: &Space) {
    match space {
        Space::Discrete { n } => {
            frame.u8(0).raw(&(*n as i64).to_le_bytes());
        }
        Space::Box { low, high } => {
            frame
                .u8(1)
                .u16(7)
                .raw(b"float32")
                .u8(1)
                .u32(low.len() as u32);
            for v in low.iter().chain(high) {
                frame.raw(&f64::from(*v).to_le_bytes());
            }
        }
    }
}

fn serve(
    mut stream: TcpStream,
    id: &'static str,
    fault: Fault,
    after: usize,
    stopped: &AtomicBool,
    steps_answered: &AtomicUsize,
) -> std::io::Result<()> {
    stream.set_nodelay(true)?;
    let (hello, payload) = read_frame(&mut stream)?;
    assert_eq!(hello, kind::HELLO);
    let num_envs = u32::from_le_bytes(payload[10..14].try_into().unwrap()) as usize;
    let mut envs: Vec<Box<dyn Env>> = (0..num_envs.max(1))
        .map(|_| env::make(id).unwrap())
        .collect();
    let (observation, action) = (envs[0].observation_space(), envs[0].action_space());
    let mut spec = FrameWriter::new(kind::SPEC);
    spec.u16(wire::VERSION)
        .u16(id.len() as u16)
        .raw(id.as_bytes())
        .u16(4)
        .raw(b"test")
        .u32(envs[0].max_episode_steps() as u32);
    space(&mut spec, &observation);
    space(&mut spec, &action);
    spec.u32(1 << 24);
    stream.write_all(&spec.finish())?;
    let obs_dim = observation.dim();
    let mut my_steps = 0;
    // Strict, as some users' envs are: an env whose episode terminated is not stepped again
    // before a reset.
    let mut terminated = vec![false; envs.len()];
    loop {
        let (frame_kind, payload) = read_frame(&mut stream)?;
        if stopped.load(Ordering::Relaxed) && fault == Fault::Die {
            return Ok(());
        }
        let mut reader = Reader::new(&payload, "request");
        match frame_kind {
            kind::RESET => {
                let count = reader.u32().unwrap() as usize;
                let mut reply = FrameWriter::new(kind::OBS);
                for _ in 0..count {
                    let index = reader.u32().unwrap() as usize;
                    let seeded = reader.u8().unwrap() == 1;
                    let seed = reader.u64().unwrap();
                    reply.f32s(&envs[index].reset(seeded.then_some(seed)).unwrap());
                    terminated[index] = false;
                }
                stream.write_all(&reply.finish())?;
            }
            kind::STEP => {
                if my_steps >= after && fault != Fault::None {
                    match fault {
                        Fault::Stall => loop {
                            std::thread::sleep(std::time::Duration::from_secs(1));
                            if stopped.load(Ordering::Relaxed) {
                                return Ok(());
                            }
                        },
                        Fault::Die => {
                            stopped.store(true, Ordering::Relaxed);
                            return Ok(());
                        }
                        Fault::Oversize => {
                            stream.write_all(&(1u32 << 30).to_le_bytes())?;
                            return Ok(());
                        }
                        _ => {}
                    }
                }
                let actions: Vec<Vec<f32>> = (0..num_envs)
                    .map(|_| match &action {
                        Space::Discrete { .. } => vec![reader.i64().unwrap() as f32],
                        Space::Box { low, .. } => {
                            let mut values = vec![0.0; low.len()];
                            reader.f32s_into(&mut values).unwrap();
                            values
                        }
                    })
                    .collect();
                let autoreset = reader.bytes(num_envs).unwrap().to_vec();
                if let Some(i) = terminated.iter().position(|&t| t) {
                    let text = format!("env {i} was stepped after its episode terminated");
                    let mut error = FrameWriter::new(kind::ERROR);
                    error.u16(3).u16(text.len() as u16).raw(text.as_bytes());
                    stream.write_all(&error.finish())?;
                    return Ok(());
                }
                let mut obs = Vec::with_capacity(num_envs * obs_dim);
                let (mut rewards, mut flags, mut finals) = (Vec::new(), Vec::new(), Vec::new());
                for (i, env) in envs.iter_mut().enumerate().take(num_envs) {
                    let step = match &action {
                        Space::Discrete { .. } => {
                            env.step(Action::Discrete(actions[i][0] as usize))
                        }
                        Space::Box { .. } => env.step(Action::Continuous(&actions[i])),
                    }
                    .unwrap();
                    // The env is served without its time limit: only termination counts here.
                    let reset = match autoreset[i] {
                        1 => step.terminated,
                        2 => true,
                        _ => false,
                    };
                    rewards.push(step.reward);
                    flags.push(u8::from(step.terminated) | if reset { 4 } else { 0 });
                    terminated[i] = step.terminated && !reset;
                    if reset {
                        finals.extend_from_slice(&step.obs);
                        obs.extend(env.reset(None).unwrap());
                    } else {
                        obs.extend(step.obs);
                    }
                }
                my_steps += 1;
                steps_answered.fetch_add(1, Ordering::Relaxed);
                if my_steps > after {
                    match fault {
                        Fault::NanObservation => obs[0] = f32::NAN,
                        Fault::InfiniteReward => rewards[0] = f64::INFINITY,
                        Fault::WrongShape => {
                            obs.pop();
                        }
                        _ => {}
                    }
                }
                let mut reply = FrameWriter::new(kind::STEPPED);
                reply.f32s(&obs);
                for r in rewards {
                    reply.raw(&r.to_le_bytes());
                }
                reply.raw(&flags).f32s(&finals);
                stream.write_all(&reply.finish())?;
            }
            kind::PING => {
                let mut reply = FrameWriter::new(kind::PONG);
                reply.raw(&payload);
                stream.write_all(&reply.finish())?;
            }
            kind::CLOSE => {
                stream.write_all(&FrameWriter::new(kind::CLOSED).finish())?;
                return Ok(());
            }
            other => panic!("the test env server got a frame of kind {other:#04x}"),
        }
    }
}
