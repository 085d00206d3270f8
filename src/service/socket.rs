//! What the WebSocket streams (a job's, a sweep's) share: the caps on open streams, and a
//! client's socket held to its limits.
//!
//! Bounded like any resource a stranger can open: connections are capped in all and per
//! followed job or sweep, a client's own messages are small, a silent client is pinged and
//! dropped when it stays silent, and one that does not read is dropped when a send stalls.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use futures_util::SinkExt;

use super::error::ApiError;
use crate::store::jobs::JobId;
use crate::store::models::ModelId;
use crate::store::sweeps::SweepId;

/// The limits of the streams of one process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamLimits {
    pub max_connections: usize,
    /// Streams of one job (or one sweep).
    pub max_per_job: usize,
    /// A ping goes out after this long without a message from the client ...
    pub ping_interval: Duration,
    /// ... and the client is dropped after this long without one (a pong counts).
    pub idle_timeout: Duration,
    /// A send that cannot complete in this time drops the client.
    pub send_timeout: Duration,
    /// Largest message a client may send (it has nothing to say but pongs and close).
    pub max_client_message: usize,
}

impl Default for StreamLimits {
    fn default() -> Self {
        StreamLimits {
            max_connections: 256,
            max_per_job: 32,
            ping_interval: Duration::from_secs(20),
            idle_timeout: Duration::from_secs(60),
            send_timeout: Duration::from_secs(10),
            max_client_message: 4096,
        }
    }
}

/// What a stream follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum Followed {
    Job(JobId),
    Sweep(SweepId),
    Model(ModelId),
}

impl std::fmt::Display for Followed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Followed::Job(id) => write!(f, "job {id}"),
            Followed::Sweep(id) => write!(f, "sweep {id}"),
            Followed::Model(id) => write!(f, "model {id}"),
        }
    }
}

/// The open streams, counted in all and per job or sweep followed.
#[derive(Debug, Default)]
pub struct StreamSlots {
    open: Arc<Mutex<OpenStreams>>,
}

#[derive(Debug, Default)]
struct OpenStreams {
    total: usize,
    per_followed: HashMap<Followed, usize>,
}

/// One open stream's place; dropping it frees the place.
pub(super) struct StreamSlot {
    open: Arc<Mutex<OpenStreams>>,
    followed: Followed,
}

impl StreamSlots {
    /// A place for one more stream of `followed`, or the problem that says which cap is full.
    pub(super) fn take(
        &self,
        followed: Followed,
        limits: &StreamLimits,
    ) -> Result<StreamSlot, ApiError> {
        let mut open = self.open.lock().unwrap_or_else(|e| e.into_inner());
        if open.total >= limits.max_connections {
            return Err(ApiError::TooManyRequests(format!(
                "this server has {} streams open, its limit",
                open.total
            )));
        }
        let of_followed = open.per_followed.entry(followed).or_default();
        if *of_followed >= limits.max_per_job {
            return Err(ApiError::TooManyRequests(format!(
                "{followed} has {of_followed} streams open, the limit per job or sweep"
            )));
        }
        *of_followed += 1;
        open.total += 1;
        Ok(StreamSlot {
            open: self.open.clone(),
            followed,
        })
    }
}

impl Drop for StreamSlot {
    fn drop(&mut self) {
        let mut open = self.open.lock().unwrap_or_else(|e| e.into_inner());
        open.total -= 1;
        if let Some(n) = open.per_followed.get_mut(&self.followed) {
            *n -= 1;
            if *n == 0 {
                open.per_followed.remove(&self.followed);
            }
        }
    }
}

/// The upgrade with the client's message size capped.
pub(super) fn capped(upgrade: WebSocketUpgrade, limits: &StreamLimits) -> WebSocketUpgrade {
    upgrade
        .max_message_size(limits.max_client_message)
        .max_frame_size(limits.max_client_message)
}

/// A client's socket with the limits it is held to.
pub(super) struct Stream {
    pub(super) socket: WebSocket,
    pub(super) limits: StreamLimits,
    /// When the client last sent anything (a pong, most likely).
    last_heard: Instant,
}

/// What a client sent, as a stream's loop takes it.
pub(super) enum Heard {
    /// A pong or anything else small: the client is alive.
    Alive,
    /// It closed, went away, or sent more than it may.
    Gone,
}

impl Stream {
    pub(super) fn new(socket: WebSocket, limits: StreamLimits) -> Stream {
        Stream {
            socket,
            limits,
            last_heard: Instant::now(),
        }
    }

    pub(super) async fn send(&mut self, message: &impl serde::Serialize) -> Result<(), String> {
        let text = serde_json::to_string(message).map_err(|e| e.to_string())?;
        self.send_frame(Message::Text(text.into())).await
    }

    pub(super) async fn send_frame(&mut self, frame: Message) -> Result<(), String> {
        let timeout = self.limits.send_timeout;
        within(timeout, self.socket.send(frame)).await
    }

    pub(super) async fn close(&mut self) -> Result<(), String> {
        let timeout = self.limits.send_timeout;
        within(timeout, self.socket.close()).await
    }

    /// Takes what the client sent (`socket.recv()`'s answer).
    pub(super) fn heard(&mut self, incoming: Option<Result<Message, axum::Error>>) -> Heard {
        match incoming {
            None | Some(Err(_)) | Some(Ok(Message::Close(_))) => Heard::Gone,
            Some(Ok(_)) => {
                self.last_heard = Instant::now();
                Heard::Alive
            }
        }
    }

    /// At each ping tick: a ping, or the end of a client silent past the idle timeout.
    pub(super) async fn ping(&mut self) -> Result<(), String> {
        if self.last_heard.elapsed() >= self.limits.idle_timeout {
            return Err("the client stayed silent past the idle timeout: dropped".into());
        }
        self.send_frame(Message::Ping(Default::default())).await
    }

    /// Sends what `read` answers, on connect and whenever it changed (read every `every`),
    /// until `ended` says of it that it has ended, or it is gone (a 404: deleted), when the
    /// stream closes normally; another failed read drops the stream. For what
    /// no worker publishes (a sweep's progress, a model's monitoring): one read a second per
    /// stream, bounded by the streams' slots.
    pub(super) async fn follow_polled<T, F, Fut>(
        &mut self,
        every: Duration,
        mut read: F,
        ended: impl Fn(&T) -> bool,
    ) -> Result<(), String>
    where
        T: serde::Serialize,
        F: FnMut() -> Fut,
        Fut: std::future::Future<Output = Result<T, ApiError>>,
    {
        let mut sent: Option<String> = None;
        let mut ping = self.pings();
        let mut poll = tokio::time::interval(every);
        poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tokio::select! {
                incoming = self.socket.recv() => match self.heard(incoming) {
                    Heard::Gone => return Ok(()),
                    Heard::Alive => {}
                },
                _ = ping.tick() => self.ping().await?,
                _ = poll.tick() => {
                    let value = match read().await {
                        Ok(value) => value,
                        Err(ApiError::NotFound(_)) => return self.close().await,
                        Err(e) => return Err(e.to_string()),
                    };
                    let text = serde_json::to_string(&value).map_err(|e| e.to_string())?;
                    if sent.as_ref() != Some(&text) {
                        self.send_frame(Message::Text(text.clone().into())).await?;
                        sent = Some(text);
                    }
                    if ended(&value) {
                        return self.close().await;
                    }
                }
            }
        }
    }

    /// The ping ticks, the first one interval from now.
    pub(super) fn pings(&self) -> tokio::time::Interval {
        let mut ping = tokio::time::interval(self.limits.ping_interval);
        ping.reset();
        ping
    }
}

/// A write to the client, dropped with it when the client stops reading for `timeout`.
async fn within(
    timeout: Duration,
    write: impl std::future::Future<Output = Result<(), axum::Error>>,
) -> Result<(), String> {
    match tokio::time::timeout(timeout, write).await {
        Ok(written) => written.map_err(|e| e.to_string()),
        Err(_) => Err("the client stopped reading: dropped".into()),
    }
}
