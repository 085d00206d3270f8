//! `GET /jobs/{id}/stream`: a WebSocket with the stored history first (so a late dashboard
//! draws the whole curve), then every new event live, closed by a final `status` message.
//! Bounded as every stream is ([`super::socket`]); the history is read and sent a page at a
//! time.

use std::time::Duration;

use axum::extract::State;
use axum::extract::ws::WebSocketUpgrade;
use axum::response::Response;
use tokio::sync::broadcast::error::RecvError;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, ApiPath, Problem, responses};
use super::lookup::find_job;
use super::socket::{Followed, Heard, Stream, capped};
use crate::events::StreamMessage;
use crate::store::jobs::JobId;
use crate::store::{JobStatus, Page};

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
    let slot = state.streams.take(Followed::Job(id), &limits)?;
    Ok(
        capped(upgrade, &limits).on_upgrade(move |socket| async move {
            let mut stream = Stream::new(socket, limits);
            if let Err(e) = follow(&state, id, &mut stream).await {
                tracing::debug!("stream of job {id} ended: {e}");
            }
            drop(slot);
        }),
    )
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
    let mut ping = stream.pings();
    let mut store_poll = tokio::time::interval(STORE_POLL);
    store_poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut changes = state.control.changes();
    loop {
        let event = tokio::select! {
            event = events.recv() => event,
            incoming = stream.socket.recv() => match stream.heard(incoming) {
                Heard::Gone => return Ok(()),
                Heard::Alive => continue,
            },
            _ = ping.tick() => {
                stream.ping().await?;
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
