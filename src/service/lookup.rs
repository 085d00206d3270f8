//! What several handlers look up or check the same way: a job by id, a list's page, an alpha,
//! an env's registration. (Handlers import this, never each other.)

use super::AppState;
use super::error::ApiError;
use crate::store::jobs::{JobId, JobRecord};
use crate::store::remote_envs::EnvLookup;

/// The job, or a 404.
pub(super) async fn find_job(state: &AppState, id: JobId) -> Result<JobRecord, ApiError> {
    state
        .store
        .job(id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("job {id} does not exist")))
}

/// A list's page as a client asked for it: its size (1 to 200, 50 when left out) and the id
/// its cursor (the previous page's `next_cursor`) names.
pub(super) fn page(
    limit: Option<i64>,
    cursor: Option<&str>,
) -> Result<(i64, Option<i64>), ApiError> {
    let limit = page_limit(limit)?;
    let before = cursor
        .map(|c| {
            c.parse::<i64>().map_err(|_| {
                ApiError::BadRequest(format!("cursor '{c}' is not one this API issued"))
            })
        })
        .transpose()?;
    Ok((limit, before))
}

/// A list's page size as a client asked for it: 1 to 200, 50 when left out.
pub(super) fn page_limit(limit: Option<i64>) -> Result<i64, ApiError> {
    let limit = limit.unwrap_or(50);
    if (1..=200).contains(&limit) {
        Ok(limit)
    } else {
        Err(ApiError::BadRequest(format!(
            "limit {limit} is outside the allowed range [1, 200]"
        )))
    }
}

/// A miscoverage rate a client asked for: in (0, 1).
pub(super) fn check_alpha(alpha: f64) -> Result<(), ApiError> {
    if alpha.is_finite() && alpha > 0.0 && alpha < 1.0 {
        Ok(())
    } else {
        Err(ApiError::Unprocessable(format!(
            "alpha {alpha} is outside the allowed range (0, 1)"
        )))
    }
}

/// Makes sure this process knows the env a request names (it may have been registered
/// through another API process): 422 when its address is not one this process may reach.
pub(super) async fn ensure_env_known(state: &AppState, name: &str) -> Result<(), ApiError> {
    match state
        .store
        .catalog_env(name, &state.config.env_hosts)
        .await?
    {
        EnvLookup::Known | EnvLookup::Unknown => Ok(()),
        EnvLookup::Refused(message) => Err(ApiError::Unprocessable(format!(
            "remote env {name}: {message}"
        ))),
    }
}
