//! `GET /jobs/{id}/stream`: a WebSocket with the stored history first (so a late dashboard
//! draws the whole curve), then every new event live, closed by a final `status` message.
//!
//! Bounded like any resource a stranger can open: connections are capped in all and per job,
//! a client's own messages are small, a silent client is pinged and dropped when it stays
//! silent, and one that does not read is dropped when a send stalls. The history is read and
//! sent a page at a time.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::State;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::response::Response;
use futures_util::SinkExt;
use tokio::sync::broadcast::error::RecvError;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, ApiPath, Problem, responses};
use super::lookup::find_job;
use crate::events::StreamMessage;
use crate::store::jobs::JobId;
use crate::store::{JobStatus, Page};

/// The limits of the streams of one process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamLimits {
    pub max_connections: usize,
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

/// The open streams, counted in all and per job.
#[derive(Debug, Default)]
pub struct StreamSlots {
    open: Arc<Mutex<OpenStreams>>,
}

#[derive(Debug, Default)]
struct OpenStreams {
    total: usize,
    per_job: HashMap<JobId, usize>,
}

/// One open stream's place; dropping it frees the place.
pub struct StreamSlot {
    open: Arc<Mutex<OpenStreams>>,
    job_id: JobId,
}

impl StreamSlots {
    /// A place for one more stream of `job_id`, or the problem that says which cap is full.
    fn take(&self, job_id: JobId, limits: &StreamLimits) -> Result<StreamSlot, ApiError> {
        let mut open = self.open.lock().unwrap_or_else(|e| e.into_inner());
        if open.total >= limits.max_connections {
            return Err(ApiError::TooManyRequests(format!(
                "this server has {} streams open, its limit",
                open.total
            )));
        }
        let of_job = open.per_job.entry(job_id).or_default();
        if *of_job >= limits.max_per_job {
            return Err(ApiError::TooManyRequests(format!(
                "job {job_id} has {of_job} streams open, the limit per job"
            )));
        }
        *of_job += 1;
        open.total += 1;
        Ok(StreamSlot {
            open: self.open.clone(),
            job_id,
        })
    }
}

impl Drop for StreamSlot {
    fn drop(&mut self) {
        let mut open = self.open.lock().unwrap_or_else(|e| e.into_inner());
        open.total -= 1;
        if let Some(n) = open.per_job.get_mut(&self.job_id) {
            *n -= 1;
            if *n == 0 {
                open.per_job.remove(&self.job_id);
            }
        }
    }
}

/// History rows read and sent per page.
const HISTORY_PAGE: u32 = 1000;

/// How often a stream reads the store for a job that no worker of this process runs.
const STORE_POLL: Duration = Duration::from_millis(500);

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(stream_job))
}

/// Follow a job live over a WebSocket.
///
/// Messages are JSON objects with a `type`: `metric`, `status`, `checkpoint`, `log` or
/// `lagged` (schema `StreamMessage`). On connect: a `status`, every stored `checkpoint` and
/// `metric`; then live events; a terminal `status` ends the stream. A subscriber that falls
/// behind gets `lagged` and the missed points again from the store. With an API token, send
/// it as the `Authorization` header or as `?token=`.
///
/// The server pings a silent client every 20 s and drops it after 60 s of silence (a pong
/// counts), drops a client that does not read for 10 s, and refuses client messages over
/// 4 KiB. At most 256 streams are open at once, 32 per job (429 beyond).
#[utoipa::path(
    get, path = "/jobs/{id}/stream", tag = "jobs", operation_id = "stream_job",
    params(
        ("id" = i64, Path, description = "Job id"),
        ("token" = Option<String>, Query, description = "The API token, for clients that cannot set headers"),
    ),
    responses(
        (status = 101, description = "Switching to the WebSocket protocol; messages follow the StreamMessage schema"),
        (status = 400, description = "Not a WebSocket upgrade request, or a malformed id in the path", body = Problem, content_type = "application/problem+json"),
        responses::Unauthorized,
        responses::ForeignOrigin,
        responses::JobNotFound,
        (status = 429, description = "Too many streams open, in all or of this job", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn stream_job(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<JobId>,
    upgrade: Result<WebSocketUpgrade, axum::extract::ws::rejection::WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let upgrade = upgrade
        .map_err(|e| ApiError::BadRequest(format!("{e}: connect with a WebSocket client")))?;
    find_job(&state, id).await?;
    let limits = state.config.stream_limits;
    let slot = state.streams.take(id, &limits)?;
    Ok(upgrade
        .max_message_size(limits.max_client_message)
        .max_frame_size(limits.max_client_message)
        .on_upgrade(move |socket| async move {
            let mut stream = Stream {
                socket,
                limits,
                last_heard: Instant::now(),
            };
            if let Err(e) = follow(&state, id, &mut stream).await {
                tracing::debug!("stream of job {id} ended: {e}");
            }
            drop(slot);
        }))
}

/// A client's socket with the limits it is held to.
struct Stream {
    socket: WebSocket,
    limits: StreamLimits,
    /// When the client last sent anything (a pong, most likely).
    last_heard: Instant,
}

impl Stream {
    async fn send(&mut self, message: &StreamMessage) -> Result<(), String> {
        let text = serde_json::to_string(message).map_err(|e| e.to_string())?;
        self.send_frame(Message::Text(text.into())).await
    }

    async fn send_frame(&mut self, frame: Message) -> Result<(), String> {
        let timeout = self.limits.send_timeout;
        within(timeout, self.socket.send(frame)).await
    }

    async fn close(&mut self) -> Result<(), String> {
        let timeout = self.limits.send_timeout;
        within(timeout, self.socket.close()).await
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

/// Sends the metric points after `*last_step` from the store, a page at a time, and advances
/// `*last_step`.
async fn send_history(
    state: &AppState,
    id: JobId,
    stream: &mut Stream,
    last_step: &mut u64,
) -> Result<(), String> {
    loop {
        let Page {
            items: points,
            more,
        } = state
            .store
            .metrics_page(id, *last_step, HISTORY_PAGE)
            .await
            .map_err(|e| e.to_string())?;
        for point in points {
            *last_step = point.step;
            stream.send(&StreamMessage::Metric(point)).await?;
        }
        if !more {
            return Ok(());
        }
    }
}

/// What a stream has sent of its job, so that what the notifier and the store both deliver
/// is sent once.
struct Sent {
    last_step: u64,
    last_checkpoint: i64,
    status: JobStatus,
}

impl Sent {
    /// Whether this message tells something new (and, if so, notes it).
    fn is_new(&mut self, message: &StreamMessage) -> bool {
        match message {
            StreamMessage::Metric(point) if point.step <= self.last_step => false,
            StreamMessage::Metric(point) => {
                self.last_step = point.step;
                true
            }
            StreamMessage::Checkpoint(info) if info.n <= self.last_checkpoint => false,
            StreamMessage::Checkpoint(info) => {
                self.last_checkpoint = info.n;
                true
            }
            StreamMessage::Status(s) => {
                self.status = s.status;
                true
            }
            _ => true,
        }
    }
}

/// Sends what the store has of the job that this stream has not sent: new metric points and
/// checkpoints, and its status when it changed. True once the job has ended (and that was
/// sent). How a stream follows a job trained by another process (a `cp-ppo worker`, another
/// server on the same database), whose events never reach this process's notifier.
async fn catch_up(
    state: &AppState,
    id: JobId,
    stream: &mut Stream,
    sent: &mut Sent,
) -> Result<bool, String> {
    // The status first: a job that had ended by then has all its points stored.
    let job = find_job(state, id).await.map_err(|e| e.to_string())?;
    send_history(state, id, stream, &mut sent.last_step).await?;
    for checkpoint in state
        .store
        .checkpoints(id)
        .await
        .map_err(|e| e.to_string())?
    {
        let message = StreamMessage::Checkpoint(checkpoint);
        if sent.is_new(&message) {
            stream.send(&message).await?;
        }
    }
    if job.status != sent.status {
        sent.status = job.status;
        stream.send(&StreamMessage::Status((&job).into())).await?;
    }
    Ok(job.status.is_terminal())
}

/// [`catch_up`] for a job that no worker of this process runs (this process's notifier tells
/// the rest); false for one that runs here.
async fn catch_up_if_elsewhere(
    state: &AppState,
    id: JobId,
    stream: &mut Stream,
    sent: &mut Sent,
) -> Result<bool, String> {
    Ok(!state.control.runs_here(id) && catch_up(state, id, stream, sent).await?)
}

async fn follow(state: &AppState, id: JobId, stream: &mut Stream) -> Result<(), String> {
    // Subscribe before reading the history, so nothing falls between the two; what both
    // deliver is told apart by its step.
    let mut events = state.notifier.subscribe(id);
    let job = find_job(state, id).await.map_err(|e| e.to_string())?;
    stream.send(&StreamMessage::Status((&job).into())).await?;
    let mut sent = Sent {
        last_step: 0,
        last_checkpoint: 0,
        status: job.status,
    };
    if catch_up(state, id, stream, &mut sent).await? {
        // A job that had ended at the start: its status again, as the closing message (one
        // that ended since was just sent).
        if job.status.is_terminal() {
            stream.send(&StreamMessage::Status((&job).into())).await?;
        }
        return stream.close().await;
    }
    let mut ping = tokio::time::interval(stream.limits.ping_interval);
    ping.reset();
    let mut store_poll = tokio::time::interval(STORE_POLL);
    store_poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut changes = state.control.changes();
    loop {
        let event = tokio::select! {
            event = events.recv() => event,
            incoming = stream.socket.recv() => match incoming {
                // The client closed, went away, or sent more than it may.
                None | Some(Err(_)) | Some(Ok(Message::Close(_))) => return Ok(()),
                Some(Ok(_)) => {
                    stream.last_heard = Instant::now();
                    continue;
                }
            },
            _ = ping.tick() => {
                if stream.last_heard.elapsed() >= stream.limits.idle_timeout {
                    return Err("the client stayed silent past the idle timeout: dropped".into());
                }
                stream.send_frame(Message::Ping(Default::default())).await?;
                continue;
            }
            _ = store_poll.tick() => {
                if catch_up_if_elsewhere(state, id, stream, &mut sent).await? {
                    return stream.close().await;
                }
                continue;
            }
            // Another process announced a change (PostgreSQL): read it now, not at the poll.
            changed = changes.recv() => {
                let ours = match changed {
                    Ok(job) => job == id,
                    Err(RecvError::Lagged(_)) => true,
                    Err(RecvError::Closed) => false,
                };
                if ours && catch_up_if_elsewhere(state, id, stream, &mut sent).await? {
                    return stream.close().await;
                }
                continue;
            }
        };
        match event {
            Ok(message) => {
                if !sent.is_new(&message) {
                    continue;
                }
                stream.send(&message).await?;
                if let StreamMessage::Status(s) = message.as_ref()
                    && s.status.is_terminal()
                {
                    return stream.close().await;
                }
            }
            Err(RecvError::Lagged(missed)) => {
                stream.send(&StreamMessage::Lagged { missed }).await?;
                send_history(state, id, stream, &mut sent.last_step).await?;
            }
            Err(RecvError::Closed) => {
                // The job ended (or this process stopped announcing it): the store has the end.
                send_history(state, id, stream, &mut sent.last_step).await?;
                let job = find_job(state, id).await.map_err(|e| e.to_string())?;
                if job.status.is_terminal() {
                    stream.send(&StreamMessage::Status((&job).into())).await?;
                    return stream.close().await;
                }
                events = state.notifier.subscribe(id);
            }
        }
    }
}
