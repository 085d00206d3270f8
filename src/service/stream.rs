//! `GET /jobs/{id}/stream`: a WebSocket with the stored history first (so a late dashboard
//! draws the whole curve), then every new event live, closed by a final `status` message.

use axum::extract::State;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::response::Response;
use futures_util::SinkExt;
use tokio::sync::broadcast::error::RecvError;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::error::{ApiError, ApiPath, Problem};
use super::jobs::find_job;
use crate::store::notify::StreamMessage;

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
#[utoipa::path(
    get, path = "/jobs/{id}/stream", tag = "jobs", operation_id = "stream_job",
    params(
        ("id" = i64, Path, description = "Job id"),
        ("token" = Option<String>, Query, description = "The API token, for clients that cannot set headers"),
    ),
    responses(
        (status = 101, description = "Switching to the WebSocket protocol; messages follow the StreamMessage schema"),
        (status = 400, description = "Not a WebSocket upgrade request, or a malformed id in the path", body = Problem, content_type = "application/problem+json"),
        (status = 401, description = "Missing or wrong bearer token", body = Problem, content_type = "application/problem+json"),
        (status = 403, description = "From a foreign web origin (Origin), or to a name that is not this loopback server's (Host)", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such job", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn stream_job(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<i64>,
    upgrade: Result<WebSocketUpgrade, axum::extract::ws::rejection::WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let upgrade = upgrade
        .map_err(|e| ApiError::BadRequest(format!("{e}: connect with a WebSocket client")))?;
    find_job(&state, id).await?;
    Ok(upgrade.on_upgrade(move |socket| async move {
        if let Err(e) = follow(state, id, socket).await {
            tracing::debug!("stream of job {id} ended: {e}");
        }
    }))
}

async fn send(socket: &mut WebSocket, message: &StreamMessage) -> Result<(), String> {
    let text = serde_json::to_string(message).map_err(|e| e.to_string())?;
    socket
        .send(Message::Text(text.into()))
        .await
        .map_err(|e| e.to_string())
}

/// Sends the metric points after `*last_step` from the store and advances `*last_step`.
async fn send_history(
    state: &AppState,
    id: i64,
    socket: &mut WebSocket,
    last_step: &mut u64,
) -> Result<(), String> {
    let points = state
        .store
        .metrics_since(id, *last_step)
        .await
        .map_err(|e| e.to_string())?;
    for point in points {
        *last_step = point.step;
        send(socket, &StreamMessage::Metric(point)).await?;
    }
    Ok(())
}

async fn follow(state: AppState, id: i64, mut socket: WebSocket) -> Result<(), String> {
    // Subscribe before reading the history, so nothing falls between the two; what both
    // deliver is told apart by its step.
    let mut events = state.notifier.subscribe(id);
    let job = find_job(&state, id).await.map_err(|e| e.to_string())?;
    send(&mut socket, &StreamMessage::Status((&job).into())).await?;
    for checkpoint in state
        .store
        .checkpoints(id)
        .await
        .map_err(|e| e.to_string())?
    {
        send(&mut socket, &StreamMessage::Checkpoint(checkpoint)).await?;
    }
    let mut last_step = 0u64;
    send_history(&state, id, &mut socket, &mut last_step).await?;
    if job.status.is_terminal() {
        send(&mut socket, &StreamMessage::Status((&job).into())).await?;
        return socket.close().await.map_err(|e| e.to_string());
    }
    loop {
        let event = tokio::select! {
            event = events.recv() => event,
            incoming = socket.recv() => match incoming {
                // The client closed or went away.
                None | Some(Err(_)) | Some(Ok(Message::Close(_))) => return Ok(()),
                Some(Ok(_)) => continue,
            },
        };
        match event {
            Ok(message) => {
                if let StreamMessage::Metric(point) = message.as_ref() {
                    if point.step <= last_step {
                        continue;
                    }
                    last_step = point.step;
                }
                send(&mut socket, &message).await?;
                if let StreamMessage::Status(s) = message.as_ref()
                    && s.status.is_terminal()
                {
                    return socket.close().await.map_err(|e| e.to_string());
                }
            }
            Err(RecvError::Lagged(missed)) => {
                send(&mut socket, &StreamMessage::Lagged { missed }).await?;
                send_history(&state, id, &mut socket, &mut last_step).await?;
            }
            Err(RecvError::Closed) => {
                // The job ended (or this process stopped announcing it): the store has the end.
                send_history(&state, id, &mut socket, &mut last_step).await?;
                let job = find_job(&state, id).await.map_err(|e| e.to_string())?;
                if job.status.is_terminal() {
                    send(&mut socket, &StreamMessage::Status((&job).into())).await?;
                    return socket.close().await.map_err(|e| e.to_string());
                }
                events = state.notifier.subscribe(id);
            }
        }
    }
}
