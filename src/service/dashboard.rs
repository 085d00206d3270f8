//! `GET /`: the live dashboard, one self-contained page embedded in the binary (no CDN: users
//! may be offline). It talks to the API with relative URLs.

use axum::response::Html;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;

const PAGE: &str = include_str!("../../dashboard/index.html");

pub fn router() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(dashboard))
}

/// The dashboard: jobs, a launch form, live reward, q-hat, coverage and width charts.
#[utoipa::path(
    get, path = "/", tag = "meta", operation_id = "dashboard", security(()),
    responses((status = 200, description = "The dashboard page", content_type = "text/html", body = String))
)]
pub async fn dashboard() -> Html<&'static str> {
    Html(PAGE)
}
