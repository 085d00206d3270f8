//! The service's one error type and its RFC 7807 `application/problem+json` rendering.

use axum::body::Bytes;
use axum::extract::rejection::{JsonRejection, PathRejection, QueryRejection};
use axum::extract::{FromRequest, FromRequestParts};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::store::StoreError;

/// An RFC 7807 problem document.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct Problem {
    /// A URI naming the kind of problem.
    #[serde(rename = "type")]
    pub kind: String,
    pub title: String,
    pub status: u16,
    /// What exactly is wrong, and what is allowed.
    pub detail: String,
}

#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    #[error("{0}")]
    BadRequest(String),
    #[error("missing or invalid bearer token")]
    Unauthorized,
    #[error("{0}")]
    Forbidden(String),
    #[error("{0}")]
    NotFound(String),
    #[error("{0}")]
    MethodNotAllowed(String),
    #[error("{0}")]
    Conflict(String),
    #[error("{0}")]
    PayloadTooLarge(String),
    #[error("{0}")]
    UnsupportedMediaType(String),
    #[error("{0}")]
    Unprocessable(String),
    #[error("{0}")]
    TooManyRequests(String),
    #[error("the request took longer than this server's limit of {0} s")]
    Timeout(f64),
    /// The database's disk, or its `--max-database-bytes`, is full.
    #[error("the database is full: delete finished jobs (DELETE /jobs/{{id}}) or give it room")]
    InsufficientStorage,
    /// Logged, never shown: the client sees a generic message.
    #[error("internal error: {0}")]
    Internal(String),
}

impl ApiError {
    fn status(&self) -> StatusCode {
        match self {
            ApiError::BadRequest(_) => StatusCode::BAD_REQUEST,
            ApiError::Unauthorized => StatusCode::UNAUTHORIZED,
            ApiError::Forbidden(_) => StatusCode::FORBIDDEN,
            ApiError::NotFound(_) => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed(_) => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::Conflict(_) => StatusCode::CONFLICT,
            ApiError::PayloadTooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::Unprocessable(_) => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::TooManyRequests(_) => StatusCode::TOO_MANY_REQUESTS,
            ApiError::Timeout(_) => StatusCode::REQUEST_TIMEOUT,
            ApiError::InsufficientStorage => StatusCode::INSUFFICIENT_STORAGE,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    fn slug(&self) -> &'static str {
        match self {
            ApiError::BadRequest(_) => "bad-request",
            ApiError::Unauthorized => "unauthorized",
            ApiError::Forbidden(_) => "forbidden",
            ApiError::NotFound(_) => "not-found",
            ApiError::MethodNotAllowed(_) => "method-not-allowed",
            ApiError::Conflict(_) => "conflict",
            ApiError::PayloadTooLarge(_) => "payload-too-large",
            ApiError::UnsupportedMediaType(_) => "unsupported-media-type",
            ApiError::Unprocessable(_) => "invalid-value",
            ApiError::TooManyRequests(_) => "too-many-requests",
            ApiError::Timeout(_) => "timeout",
            ApiError::InsufficientStorage => "insufficient-storage",
            ApiError::Internal(_) => "internal",
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        let detail = match &self {
            ApiError::Internal(message) => {
                tracing::error!("{message}");
                "the server failed to handle this request; it has been logged".to_string()
            }
            other => other.to_string(),
        };
        let problem = Problem {
            kind: format!("urn:cp-ppo:problem:{}", self.slug()),
            title: status.canonical_reason().unwrap_or("error").to_string(),
            status: status.as_u16(),
            detail,
        };
        let mut response = (status, axum::Json(problem)).into_response();
        response.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/problem+json"),
        );
        if let ApiError::Unauthorized = self {
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        response
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        match e {
            StoreError::QueueFull { queued, what } => ApiError::TooManyRequests(format!(
                "the queue is full ({queued} {what} queued); retry later"
            )),
            missing @ StoreError::NoCheckpoint(..) => ApiError::NotFound(missing.to_string()),
            gone @ StoreError::EnvGone(_) => ApiError::Unprocessable(gone.to_string()),
            StoreError::IdempotencyConflict => ApiError::Unprocessable(
                "this Idempotency-Key was already used with a different request body".into(),
            ),
            full if full.is_full() => {
                tracing::error!("{full}");
                ApiError::InsufficientStorage
            }
            other => ApiError::Internal(other.to_string()),
        }
    }
}

impl From<JsonRejection> for ApiError {
    fn from(rejection: JsonRejection) -> Self {
        let detail = rejection.body_text();
        match rejection {
            JsonRejection::JsonSyntaxError(_) => ApiError::BadRequest(detail),
            JsonRejection::MissingJsonContentType(_) => ApiError::UnsupportedMediaType(
                "send the body as JSON with Content-Type: application/json".into(),
            ),
            JsonRejection::BytesRejection(_)
                if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE =>
            {
                ApiError::PayloadTooLarge(detail)
            }
            JsonRejection::JsonDataError(_) => ApiError::Unprocessable(detail),
            _ => ApiError::BadRequest(detail),
        }
    }
}

impl From<PathRejection> for ApiError {
    fn from(rejection: PathRejection) -> Self {
        ApiError::BadRequest(rejection.body_text())
    }
}

impl From<QueryRejection> for ApiError {
    fn from(rejection: QueryRejection) -> Self {
        ApiError::BadRequest(rejection.body_text())
    }
}

/// `axum::Json` whose rejections are problem documents.
///
/// axum's Json parses through serde_path_to_error, to name a bad field's path in its message,
/// which costs about as much again as the parse (a seventh of a single-state `/predict`'s own
/// CPU time). A body sent as `application/json` is parsed by serde_json alone first; only one
/// that fails is parsed again by axum's, for its message. Any other content type is axum's to
/// judge (`application/problem+json` is JSON, `text/plain` is not).
pub struct ApiJson<T>(pub T);

impl<T: DeserializeOwned, S: Send + Sync> FromRequest<S> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(request: axum::extract::Request, state: &S) -> Result<Self, ApiError> {
        let plain_json = request
            .headers()
            .get(header::CONTENT_TYPE)
            .is_some_and(|t| t == "application/json");
        if !plain_json {
            let axum::Json(value) = axum::Json::from_request(request, state).await?;
            return Ok(ApiJson(value));
        }
        let body = Bytes::from_request(request, state)
            .await
            .map_err(JsonRejection::from)?;
        match serde_json::from_slice(&body) {
            Ok(value) => Ok(ApiJson(value)),
            Err(_) => {
                let axum::Json(value) = axum::Json::from_bytes(&body)?;
                Ok(ApiJson(value))
            }
        }
    }
}

/// `axum::extract::Query` whose rejections are problem documents.
#[derive(FromRequestParts)]
#[from_request(via(axum::extract::Query), rejection(ApiError))]
pub struct ApiQuery<T>(pub T);

/// `axum::extract::Path` whose rejections (`/jobs/abc`) are problem documents.
#[derive(FromRequestParts)]
#[from_request(via(axum::extract::Path), rejection(ApiError))]
pub struct ApiPath<T>(pub T);

/// What no route matches: a problem document, as every other error.
pub async fn no_route(uri: axum::http::Uri) -> ApiError {
    ApiError::NotFound(format!(
        "no route {}; the API is listed at /docs",
        uri.path()
    ))
}

/// A route asked with a method it does not take.
pub async fn wrong_method(method: axum::http::Method, uri: axum::http::Uri) -> ApiError {
    ApiError::MethodNotAllowed(format!(
        "{} does not take {method}; the API is listed at /docs",
        uri.path()
    ))
}

/// The request time limit, answered as a problem document (tower-http's timeout answers an
/// empty body). The stream route is outside it.
pub async fn time_limit(
    axum::extract::State(limit): axum::extract::State<std::time::Duration>,
    request: axum::extract::Request,
    next: axum::middleware::Next,
) -> Response {
    match tokio::time::timeout(limit, next.run(request)).await {
        Ok(response) => response,
        Err(_) => ApiError::Timeout(limit.as_secs_f64()).into_response(),
    }
}

/// The problem responses many routes share, for their OpenAPI `responses(...)`: one
/// description each, written once. Types of the document only: nothing builds them.
#[allow(dead_code)]
pub mod responses {
    use super::Problem;

    /// Every route but `/health` and the dashboard, on a server with a token.
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 401,
        description = "Missing or wrong bearer token",
        content_type = "application/problem+json"
    )]
    pub struct Unauthorized(Problem);

    /// Every state-changing route and the stream (`service::origin`).
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 403,
        description = "From a foreign web origin (Origin), or to a name that is not this loopback server's (Host)",
        content_type = "application/problem+json"
    )]
    pub struct ForeignOrigin(Problem);

    /// A route of one job.
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 404,
        description = "No such job",
        content_type = "application/problem+json"
    )]
    pub struct JobNotFound(Problem);

    /// A route of one sweep.
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 404,
        description = "No such sweep",
        content_type = "application/problem+json"
    )]
    pub struct SweepNotFound(Problem);

    /// A route of one model.
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 404,
        description = "No such model",
        content_type = "application/problem+json"
    )]
    pub struct ModelNotFound(Problem);

    /// A route of one checkpoint of a job.
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 404,
        description = "No such job or checkpoint",
        content_type = "application/problem+json"
    )]
    pub struct JobOrCheckpointNotFound(Problem);

    /// A route with ids in its path (`ApiPath`).
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 400,
        description = "A malformed id in the path",
        content_type = "application/problem+json"
    )]
    pub struct BadPathId(Problem);

    /// A route with ids in its path and a query.
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 400,
        description = "A bad query, or a malformed id in the path",
        content_type = "application/problem+json"
    )]
    pub struct BadQueryOrPathId(Problem);

    /// A route with a JSON body.
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 400,
        description = "Malformed JSON",
        content_type = "application/problem+json"
    )]
    pub struct MalformedJson(Problem);

    /// A route with a JSON body (`ApiJson`).
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 415,
        description = "The body is not JSON",
        content_type = "application/problem+json"
    )]
    pub struct NotJson(Problem);

    /// A route with a body (`DefaultBodyLimit`).
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 413,
        description = "Body too large",
        content_type = "application/problem+json"
    )]
    pub struct BodyTooLarge(Problem);

    /// A route that needs a checkpoint of a job.
    #[derive(utoipa::IntoResponses)]
    #[response(
        status = 409,
        description = "The job has no checkpoint yet",
        content_type = "application/problem+json"
    )]
    pub struct NoCheckpointYet(Problem);
}
