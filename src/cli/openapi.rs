//! `cp-ppo openapi`: prints the service's OpenAPI document.

use super::CliResult;

pub(super) fn openapi() -> CliResult {
    let doc = cp_ppo::service::openapi()
        .to_pretty_json()
        .map_err(|e| e.to_string())?;
    println!("{doc}");
    Ok(())
}
