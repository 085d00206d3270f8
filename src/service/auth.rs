//! Bearer-token authentication: with `--api-token` every route but `/health` and the dashboard page `/` needs
//! `Authorization: Bearer <token>`; a WebSocket may send the token as `?token=` instead,
//! since browsers cannot set headers on a WebSocket.

use axum::extract::{Request, State};
use axum::http::header;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use subtle::ConstantTimeEq;
use utoipa::Modify;
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};

use super::AppState;
use super::error::ApiError;

pub async fn require_token(
    State(state): State<AppState>,
    request: Request,
    next: Next,
) -> Response {
    let Some(expected) = state.config.api_token.as_deref() else {
        return next.run(request).await;
    };
    // The page itself holds no data; it asks for the token (`?token=`) and sends it on its calls.
    if matches!(request.uri().path(), "/health" | "/") {
        return next.run(request).await;
    }
    let from_header = request
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "));
    // Percent-decoded, as clients encode it.
    let from_query = request
        .uri()
        .query()
        .filter(|_| request.uri().path().ends_with("/stream"))
        .and_then(|q| {
            form_urlencoded::parse(q.as_bytes())
                .find(|(k, _)| k == "token")
                .map(|(_, v)| v.into_owned())
        });
    match from_header.map(str::to_owned).or(from_query) {
        Some(given) if tokens_match(&given, expected) => next.run(request).await,
        _ => ApiError::Unauthorized.into_response(),
    }
}

/// Constant-time in the token's content (the length is not secret).
fn tokens_match(given: &str, expected: &str) -> bool {
    given.len() == expected.len() && bool::from(given.as_bytes().ct_eq(expected.as_bytes()))
}

/// Declares the bearer scheme in the OpenAPI document.
pub struct BearerScheme;

impl Modify for BearerScheme {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "The server's API token, when it runs with one: every route but /health \
                         and the dashboard then needs it (the stream also takes it as ?token=)",
                    ))
                    .build(),
            ),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::tokens_match;

    #[test]
    fn tokens_compare_by_content_and_length() {
        assert!(tokens_match("s3cret", "s3cret"));
        assert!(!tokens_match("s3cres", "s3cret"));
        assert!(!tokens_match("s3cre", "s3cret"));
        assert!(!tokens_match("", "s3cret"));
    }
}
