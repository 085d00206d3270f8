//! Registered remote envs (env::remote): the store is their truth; each process puts them in
//! its catalog before a job or a checkpoint names them.

use super::{Dialect, Store, StoreError, parse_json, to_json};
use crate::env::{self, remote::AddressPolicy, remote::Registration};

/// A registration as stored, with when it was made.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredEnv {
    pub registration: Registration,
    pub created_at: String,
}

/// Why a registration could not be deleted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EnvDeletion {
    Deleted,
    NotFound,
    /// Jobs name it: their checkpoints need its spaces to be read.
    InUse {
        jobs: i64,
    },
}

impl Store {
    /// Stores a new registration; false (nothing stored) when the name is taken.
    pub async fn register_env(&self, registration: &Registration) -> Result<bool, StoreError> {
        let inserted = sqlx::query(concat!(
            "INSERT INTO remote_envs (name, registration, created_at) VALUES ($1, $2, ",
            now!(),
            ") ON CONFLICT (name) DO NOTHING"
        ))
        .bind(&registration.name)
        .bind(to_json(registration)?)
        .execute(&self.pool)
        .await?;
        Ok(inserted.rows_affected() == 1)
    }

    /// The registration of `name`.
    pub async fn remote_env(&self, name: &str) -> Result<Option<StoredEnv>, StoreError> {
        let row: Option<(String, String)> =
            sqlx::query_as("SELECT registration, created_at FROM remote_envs WHERE name = $1")
                .bind(name)
                .fetch_optional(&self.pool)
                .await?;
        row.map(stored_env).transpose()
    }

    /// Every registration, by name.
    pub async fn remote_envs(&self) -> Result<Vec<StoredEnv>, StoreError> {
        let rows: Vec<(String, String)> =
            sqlx::query_as("SELECT registration, created_at FROM remote_envs ORDER BY name")
                .fetch_all(&self.pool)
                .await?;
        rows.into_iter().map(stored_env).collect()
    }

    /// Deletes the registration of `name` unless a job names it (checked in the same
    /// transaction, under the registration's lock, so a job created meanwhile is never left
    /// without its env).
    pub async fn delete_env(&self, name: &str) -> Result<EnvDeletion, StoreError> {
        let mut tx = self.write_transaction().await?;
        if self.dialect() == Dialect::Postgres {
            sqlx::query("SELECT name FROM remote_envs WHERE name = $1 FOR UPDATE")
                .bind(name)
                .execute(&mut *tx)
                .await?;
        }
        let jobs: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE env = $1")
            .bind(name)
            .fetch_one(&mut *tx)
            .await?;
        if jobs > 0 {
            return Ok(EnvDeletion::InUse { jobs });
        }
        let deleted = sqlx::query("DELETE FROM remote_envs WHERE name = $1")
            .bind(name)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(if deleted.rows_affected() == 1 {
            EnvDeletion::Deleted
        } else {
            EnvDeletion::NotFound
        })
    }
}

impl Store {
    /// Whether `name` is registered, holding its registration for the rest of the transaction
    /// on PostgreSQL (a share lock a delete waits for; SQLite's write transactions are serial).
    pub(super) async fn hold_env(
        &self,
        tx: &mut sqlx::Transaction<'static, sqlx::Any>,
        name: &str,
    ) -> Result<bool, StoreError> {
        let query = match self.dialect() {
            Dialect::Postgres => "SELECT name FROM remote_envs WHERE name = $1 FOR SHARE",
            Dialect::Sqlite => "SELECT name FROM remote_envs WHERE name = $1",
        };
        Ok(sqlx::query(query)
            .bind(name)
            .fetch_optional(&mut **tx)
            .await?
            .is_some())
    }
}

fn stored_env((registration, created_at): (String, String)) -> Result<StoredEnv, StoreError> {
    Ok(StoredEnv {
        registration: parse_json(&registration, "remote env registration")?,
        created_at,
    })
}

/// Where an env name stands in this process once [`Store::catalog_env`] looked it up.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EnvLookup {
    /// A built-in env, or a remote env in the catalog.
    Known,
    /// Neither built in nor registered.
    Unknown,
    /// Registered, but its address is not one this process may connect to.
    Refused(String),
}

impl Store {
    /// Makes this process's env catalog agree with the store on `name` (another process may
    /// have registered, deleted or re-registered it): reads the registration, checks its
    /// address against `policy` and puts it in the catalog, or takes a deleted one out.
    pub async fn catalog_env(
        &self,
        name: &str,
        policy: &AddressPolicy,
    ) -> Result<EnvLookup, StoreError> {
        if env::is_builtin(name) {
            return Ok(EnvLookup::Known);
        }
        // The store is the truth: another process may have deleted or re-registered the name.
        let Some(stored) = self.remote_env(name).await? else {
            env::remote::unregister(name);
            return Ok(EnvLookup::Unknown);
        };
        if env::remote::lookup(name).is_some_and(|known| known.registration == stored.registration)
        {
            return Ok(EnvLookup::Known);
        }
        Ok(match admit(stored.registration, policy.clone()).await {
            Ok(()) => EnvLookup::Known,
            Err(refused) => EnvLookup::Refused(refused),
        })
    }

    /// Puts every registration the store has into this process's catalog; those whose address
    /// `policy` refuses are left out (and named in the log).
    pub async fn catalog_all_envs(&self, policy: &AddressPolicy) -> Result<(), StoreError> {
        for stored in self.remote_envs().await? {
            let name = stored.registration.name.clone();
            if let Err(refused) = admit(stored.registration, policy.clone()).await {
                tracing::warn!("remote env {name} is not available here: {refused}");
            }
        }
        Ok(())
    }
}

/// Resolves and checks the address (DNS may block: off the async threads), then catalogs it.
async fn admit(registration: Registration, policy: AddressPolicy) -> Result<(), String> {
    let address = registration.address.clone();
    let addresses = tokio::task::spawn_blocking(move || policy.resolve(&address))
        .await
        .map_err(|e| format!("resolving the address failed: {e}"))??;
    env::remote::register(registration, addresses);
    Ok(())
}
