//! Browser-safe defaults. A web page the user visits can send requests to a server on their
//! machine: a cross-origin POST goes out without a CORS preflight when its type is "simple",
//! a WebSocket is not subject to CORS at all, and DNS rebinding lets a foreign name resolve to
//! 127.0.0.1. So:
//! - a request that changes state (any method but GET, HEAD and OPTIONS) or opens a WebSocket
//!   and carries an `Origin` (every browser request does) must come from this server's own
//!   origin or one given with `--allowed-origin`; clients that are not browsers send none;
//! - a server bound to a loopback address answers only `Host` names of the loopback
//!   (`localhost`, `127.x.y.z`, `[::1]`) or ones given with `--allowed-host`.
//!
//! Refusals are 403 problem documents.

use axum::extract::{Request, State};
use axum::http::{HeaderMap, Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::AppState;
use super::error::ApiError;

pub async fn guard(State(state): State<AppState>, request: Request, next: Next) -> Response {
    match check(&state.config, request.method(), request.headers()) {
        Ok(()) => next.run(request).await,
        Err(e) => e.into_response(),
    }
}

fn check(
    config: &super::ServiceConfig,
    method: &Method,
    headers: &HeaderMap,
) -> Result<(), ApiError> {
    let text = |name| headers.get(name).and_then(|v| v.to_str().ok());
    let host = text(header::HOST).unwrap_or("");
    if config.loopback_only
        && !is_loopback_name(host_name(host))
        && !config
            .allowed_hosts
            .iter()
            .any(|h| h == host || h == host_name(host))
    {
        return Err(ApiError::Forbidden(format!(
            "Host '{host}' is not a name of this server, which listens on the loopback only; \
             start it with --allowed-host to accept another name"
        )));
    }
    let upgrade = text(header::UPGRADE).is_some_and(|u| u.eq_ignore_ascii_case("websocket"));
    let changes_state = !matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS);
    if let Some(origin) = text(header::ORIGIN)
        && (changes_state || upgrade)
        && !same_origin(origin, host)
        && !config.allowed_origins.iter().any(|o| o == origin)
    {
        return Err(ApiError::Forbidden(format!(
            "requests from the web page of {origin} are refused: only this server's own pages \
             may change state or open a stream; start it with --allowed-origin {origin} to \
             accept that page"
        )));
    }
    Ok(())
}

/// `http://HOST[:PORT]` naming the authority the request was sent to.
fn same_origin(origin: &str, host: &str) -> bool {
    let authority = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"));
    !host.is_empty() && authority.is_some_and(|a| a.eq_ignore_ascii_case(host))
}

/// The name in a Host header, without its port (an IPv6 literal keeps its brackets).
fn host_name(host: &str) -> &str {
    if host.starts_with('[') {
        return host.find(']').map_or(host, |end| &host[..=end]);
    }
    host.rsplit_once(':').map_or(host, |(name, _)| name)
}

fn is_loopback_name(name: &str) -> bool {
    name.eq_ignore_ascii_case("localhost")
        || name == "[::1]"
        || name
            .parse::<std::net::Ipv4Addr>()
            .is_ok_and(|ip| ip.is_loopback())
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    fn headers(pairs: &[(header::HeaderName, &str)]) -> HeaderMap {
        let mut map = HeaderMap::new();
        for (name, value) in pairs {
            map.insert(name.clone(), HeaderValue::from_str(value).unwrap());
        }
        map
    }

    fn loopback() -> crate::service::ServiceConfig {
        crate::service::ServiceConfig {
            loopback_only: true,
            ..Default::default()
        }
    }

    #[test]
    fn a_foreign_page_cannot_post_or_open_a_stream_but_this_servers_own_pages_can() {
        let config = loopback();
        let from =
            |origin: &str| headers(&[(header::HOST, "127.0.0.1:8080"), (header::ORIGIN, origin)]);
        assert!(check(&config, &Method::POST, &from("http://127.0.0.1:8080")).is_ok());
        let refused_origin = |result: Result<(), ApiError>, origin: &str| {
            assert!(
                matches!(&result, Err(ApiError::Forbidden(m)) if m.contains(origin)),
                "{origin}: {result:?}"
            )
        };
        refused_origin(
            check(&config, &Method::POST, &from("https://evil.example")),
            "https://evil.example",
        );
        refused_origin(check(&config, &Method::POST, &from("null")), "null");
        assert!(check(&config, &Method::GET, &from("https://evil.example")).is_ok());
        let mut stream = from("https://evil.example");
        stream.insert(header::UPGRADE, HeaderValue::from_static("websocket"));
        refused_origin(
            check(&config, &Method::GET, &stream),
            "https://evil.example",
        );
        // curl and the SDK clients send no Origin.
        assert!(
            check(
                &config,
                &Method::POST,
                &headers(&[(header::HOST, "localhost:8080")])
            )
            .is_ok()
        );
        let allowed = crate::service::ServiceConfig {
            allowed_origins: vec!["https://lab.example".into()],
            ..loopback()
        };
        assert!(check(&allowed, &Method::POST, &from("https://lab.example")).is_ok());
    }

    #[test]
    fn a_loopback_server_answers_only_loopback_names_or_allowed_ones() {
        let config = loopback();
        for host in [
            "localhost:8080",
            "127.0.0.1:8080",
            "127.3.2.1",
            "[::1]:8080",
            "LOCALHOST",
        ] {
            assert!(
                check(&config, &Method::GET, &headers(&[(header::HOST, host)])).is_ok(),
                "{host}"
            );
        }
        for host in ["rebind.example:8080", "10.0.0.1:8080", ""] {
            assert!(
                check(&config, &Method::GET, &headers(&[(header::HOST, host)])).is_err(),
                "{host}"
            );
        }
        let allowed = crate::service::ServiceConfig {
            allowed_hosts: vec!["box.lan".into()],
            ..loopback()
        };
        assert!(
            check(
                &allowed,
                &Method::GET,
                &headers(&[(header::HOST, "box.lan:8080")])
            )
            .is_ok()
        );
        let public = crate::service::ServiceConfig::default();
        assert!(
            check(
                &public,
                &Method::GET,
                &headers(&[(header::HOST, "box.lan:8080")])
            )
            .is_ok()
        );
    }
}
