//! One TCP connection to an env server: frames out and in with a deadline per reply, a bounded
//! frame size, and a heartbeat that PINGs the server while the connection is idle (so that a
//! server's idle timeout only frees the envs of clients that are gone).

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::RemoteFault;
use super::wire::{self, FrameWriter, Reader, WireError, kind};

/// How long a connect may take.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);
/// A connection idle this long gets a PING.
pub const HEARTBEAT_AFTER: Duration = Duration::from_secs(5);
/// How long a clean close waits for CLOSED.
const CLOSE_TIMEOUT: Duration = Duration::from_secs(1);

/// Why a request failed: the fault's kind and a sentence for a person.
pub type Failure = (RemoteFault, String);

struct Link {
    stream: TcpStream,
    /// Each reply must arrive within this.
    timeout: Duration,
    /// Largest reply frame accepted (length prefix excluded).
    max_frame: usize,
    last_used: Instant,
    buffer: Vec<u8>,
    /// Set once a request failed: the stream's position is unknown, nothing more is sent.
    broken: Option<Failure>,
}

/// A connection to an env server; requests are serialised through it.
pub struct Connection {
    link: Arc<Mutex<Link>>,
    stop: Arc<AtomicBool>,
    heartbeat: Option<JoinHandle<()>>,
}

impl Connection {
    /// Connects to the first of `addresses` that answers.
    pub fn open(addresses: &[SocketAddr], timeout: Duration) -> Result<Connection, Failure> {
        let mut last = None;
        for address in addresses {
            match TcpStream::connect_timeout(address, CONNECT_TIMEOUT) {
                Ok(stream) => {
                    // Every request is one small frame answered at once: Nagle would hold it.
                    stream
                        .set_nodelay(true)
                        .map_err(|e| (RemoteFault::Unreachable, e.to_string()))?;
                    let link = Arc::new(Mutex::new(Link {
                        stream,
                        timeout,
                        max_frame: SPEC_FRAME_LIMIT,
                        last_used: Instant::now(),
                        buffer: Vec::new(),
                        broken: None,
                    }));
                    let stop = Arc::new(AtomicBool::new(false));
                    let heartbeat = std::thread::Builder::new()
                        .name("env-heartbeat".into())
                        .spawn({
                            let (link, stop) = (link.clone(), stop.clone());
                            move || heartbeat(&link, &stop)
                        })
                        .map_err(|e| (RemoteFault::Unreachable, e.to_string()))?;
                    return Ok(Connection {
                        link,
                        stop,
                        heartbeat: Some(heartbeat),
                    });
                }
                Err(e) => last = Some(format!("cannot connect to {address}: {e}")),
            }
        }
        Err((
            RemoteFault::Unreachable,
            last.unwrap_or_else(|| "the address resolves to nothing".into()),
        ))
    }

    /// Sets the largest reply accepted from now on (once the spaces are known).
    pub fn limit_frames(&self, max_frame: usize) {
        lock(&self.link).max_frame = max_frame;
    }

    /// Sends `frame`, reads the reply, checks it is of kind `expected` and hands its payload to
    /// `parse`. Any failure breaks the connection for good.
    pub fn request<T>(
        &self,
        frame: &[u8],
        expected: u8,
        parse: impl FnOnce(&mut Reader<'_>) -> Result<T, Failure>,
    ) -> Result<T, Failure> {
        let mut link = lock(&self.link);
        if let Some(failure) = &link.broken {
            return Err(failure.clone());
        }
        let outcome = link.exchange(frame).and_then(|reply_kind| {
            let payload = &link.buffer[..];
            wire::expect_kind(reply_kind, payload, expected).map_err(wire_failure)?;
            let mut reader = Reader::new(payload, kind_name(expected));
            parse(&mut reader)
        });
        link.last_used = Instant::now();
        if let Err(failure) = &outcome {
            link.broken = Some(failure.clone());
        }
        outcome
    }
}

impl Drop for Connection {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(heartbeat) = self.heartbeat.take() {
            heartbeat.thread().unpark();
            let _ = heartbeat.join();
        }
        // A clean close frees the server's envs at once; a server already gone is no error.
        let mut link = lock(&self.link);
        if link.broken.is_none() {
            link.timeout = CLOSE_TIMEOUT;
            let _ = link.exchange(&FrameWriter::new(kind::CLOSE).finish());
        }
        let _ = link.stream.shutdown(std::net::Shutdown::Both);
    }
}

/// The SPEC may describe spaces up to the registration's caps: 2^20 observation values and
/// 2^16 action values, two f64 bounds each, with room for the strings.
const SPEC_FRAME_LIMIT: usize = ((1 << 20) + (1 << 16)) * 16 + (1 << 18);

fn lock(link: &Mutex<Link>) -> MutexGuard<'_, Link> {
    // A panic while holding the link leaves at worst a broken stream, which `broken` reports.
    link.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn kind_name(kind: u8) -> &'static str {
    match kind {
        kind::SPEC => "SPEC",
        kind::OBS => "OBS",
        kind::STEPPED => "STEPPED",
        kind::PONG => "PONG",
        kind::CLOSED => "CLOSED",
        _ => "a reply",
    }
}

fn wire_failure(e: WireError) -> Failure {
    match e {
        WireError::Server { .. } => (RemoteFault::Server, e.to_string()),
        WireError::Malformed(_) => (RemoteFault::Protocol, e.to_string()),
    }
}

impl Link {
    /// Writes `frame` and reads one reply frame into `buffer`; returns its kind.
    fn exchange(&mut self, frame: &[u8]) -> Result<u8, Failure> {
        // One deadline for the whole exchange: a server that reads a byte now and then must not
        // keep a write (or the heartbeat, or a cancel waiting on it) going for ever.
        let deadline = Instant::now() + self.timeout;
        self.write_all_by(frame, deadline)?;
        let mut header = [0u8; 4];
        self.read_exact_by(&mut header, deadline)?;
        let length = u32::from_le_bytes(header) as usize;
        if length == 0 || length > self.max_frame {
            return Err((
                RemoteFault::Protocol,
                format!(
                    "oversize frame: the server announced {length} bytes, more than the {} \
                     this env's spaces allow",
                    self.max_frame
                ),
            ));
        }
        let mut buffer = std::mem::take(&mut self.buffer);
        buffer.resize(length, 0);
        let read = self.read_exact_by(&mut buffer, deadline);
        let reply_kind = buffer[0];
        buffer.drain(..1);
        self.buffer = buffer;
        read.map(|()| reply_kind)
    }

    fn write_all_by(&mut self, mut frame: &[u8], deadline: Instant) -> Result<(), Failure> {
        while !frame.is_empty() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(self.stalled());
            }
            self.stream
                .set_write_timeout(Some(left))
                .map_err(|e| self.io_failure(e))?;
            match self.stream.write(frame) {
                Ok(0) => {
                    return Err((
                        RemoteFault::Closed,
                        "the env server closed the connection".into(),
                    ));
                }
                Ok(n) => frame = &frame[n..],
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.io_failure(e)),
            }
        }
        Ok(())
    }

    fn read_exact_by(&mut self, mut out: &mut [u8], deadline: Instant) -> Result<(), Failure> {
        while !out.is_empty() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(self.stalled());
            }
            self.stream
                .set_read_timeout(Some(left))
                .map_err(|e| self.io_failure(e))?;
            match self.stream.read(out) {
                Ok(0) => {
                    return Err((
                        RemoteFault::Closed,
                        "the env server closed the connection".into(),
                    ));
                }
                Ok(n) => out = &mut out[n..],
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.io_failure(e)),
            }
        }
        Ok(())
    }

    fn stalled(&self) -> Failure {
        (
            RemoteFault::Timeout,
            format!(
                "no reply within {} s (the env server stalled)",
                self.timeout.as_secs_f64()
            ),
        )
    }

    fn io_failure(&self, e: std::io::Error) -> Failure {
        match e.kind() {
            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut => self.stalled(),
            _ => (
                RemoteFault::Closed,
                format!("the connection to the env server broke: {e}"),
            ),
        }
    }
}

/// PINGs the server whenever the connection has been idle for [`HEARTBEAT_AFTER`].
fn heartbeat(link: &Mutex<Link>, stop: &AtomicBool) {
    let mut nonce = 0u64;
    while !stop.load(Ordering::Relaxed) {
        std::thread::park_timeout(Duration::from_millis(500));
        if stop.load(Ordering::Relaxed) {
            return;
        }
        let mut link = lock(link);
        if link.broken.is_some() || link.last_used.elapsed() < HEARTBEAT_AFTER {
            continue;
        }
        nonce += 1;
        let mut frame = FrameWriter::new(kind::PING);
        frame.u64(nonce);
        let outcome = link.exchange(&frame.finish()).and_then(|reply_kind| {
            wire::expect_kind(reply_kind, &link.buffer, kind::PONG).map_err(wire_failure)?;
            let mut reader = Reader::new(&link.buffer, "PONG");
            let echoed = reader.u64().map_err(wire_failure)?;
            reader.end().map_err(wire_failure)?;
            if echoed == nonce {
                Ok(())
            } else {
                Err((
                    RemoteFault::Protocol,
                    format!("PONG echoed {echoed}, not the PING's {nonce}"),
                ))
            }
        });
        link.last_used = Instant::now();
        if let Err(failure) = outcome {
            link.broken = Some(failure);
        }
    }
}
