//! Named models: a name that clients query while newer runs train, numbered versions that each
//! pin one stored checkpoint, and aliases (`champion`) that point at a version and move. A
//! version keeps its checkpoint, and with it the checkpoint's calibrations, out of the
//! checkpoint retention and out of a job's delete.

use sqlx::Any;

use super::jobs::JobId;
use super::{Page, Store, StoreError};

typed_id! {
    /// A model's id, the `models` table's key.
    ModelId
}

/// A model as stored, with its versions (oldest first) and aliases (by name).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelRecord {
    pub id: ModelId,
    pub name: String,
    pub description: Option<String>,
    pub created_at: String,
    pub versions: Vec<VersionRecord>,
    pub aliases: Vec<AliasRecord>,
    /// Whether a calibration that serves one of its versions (the newest succeeded one of the
    /// version's checkpoint, per policy) has raised its monitoring alarm.
    pub alarm: bool,
}

#[derive(Debug, Clone, PartialEq, sqlx::FromRow)]
pub struct VersionRecord {
    pub version: i64,
    pub job_id: JobId,
    pub checkpoint_n: i64,
    pub created_at: String,
}

#[derive(Debug, Clone, PartialEq, sqlx::FromRow)]
pub struct AliasRecord {
    pub alias: String,
    pub version: i64,
    pub updated_at: String,
}

/// Which version of a model a request names.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum VersionSelector {
    /// The newest version.
    Latest,
    Number(i64),
    Alias(String),
}

/// The version a model reference resolved to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResolvedVersion {
    pub model_id: ModelId,
    pub version: i64,
    pub job_id: JobId,
    pub checkpoint_n: i64,
}

/// Why a version could not be registered.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VersionRefused {
    NoModel,
    NoJob,
    /// The job has no such checkpoint (any more).
    NoCheckpoint(i64),
    /// The job has no checkpoint at all yet.
    NoCheckpointYet,
}

/// What a version's delete did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VersionDelete {
    Deleted,
    NotFound,
    /// These aliases point at it: move or delete them first.
    Aliased(Vec<String>),
}

/// What an alias's move did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AliasSet {
    /// It now points at the version; it pointed at `previous` before (None: a new alias).
    Set {
        previous: Option<i64>,
    },
    NoModel,
    NoVersion,
}

/// The versions of the model named `$1`, as [`ResolvedVersion`]'s columns.
macro_rules! resolve_from {
    () => {
        "SELECT v.model_id, v.version, v.job_id, v.checkpoint_n \
         FROM model_versions v JOIN models m ON m.id = v.model_id WHERE m.name = $1"
    };
}

macro_rules! holding_from {
    () => {
        "SELECT m.name, v.version FROM model_versions v JOIN models m ON m.id = v.model_id WHERE"
    };
}

impl Store {
    /// Stores a new model; None when the name is taken.
    pub async fn create_model(
        &self,
        name: &str,
        description: Option<&str>,
    ) -> Result<Option<ModelRecord>, StoreError> {
        let mut tx = self.write_transaction().await?;
        let created: Option<(ModelId, String)> = sqlx::query_as(concat!(
            "INSERT INTO models (name, description, created_at) VALUES ($1, $2, ",
            now!(),
            ") ON CONFLICT (name) DO NOTHING RETURNING id, created_at"
        ))
        .bind(name)
        .bind(description)
        .fetch_optional(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(created.map(|(id, created_at)| ModelRecord {
            id,
            name: name.to_owned(),
            description: description.map(str::to_owned),
            created_at,
            versions: Vec::new(),
            aliases: Vec::new(),
            alarm: false,
        }))
    }

    /// The model named `name`, with its versions and aliases.
    pub async fn model(&self, name: &str) -> Result<Option<ModelRecord>, StoreError> {
        let row: Option<ModelRow> =
            sqlx::query_as("SELECT id, name, description, created_at FROM models WHERE name = $1")
                .bind(name)
                .fetch_optional(&self.pool)
                .await?;
        Ok(self.with_versions(row.into_iter().collect()).await?.pop())
    }

    /// Models by name, one page of `limit` with names after `after` (plus whether more
    /// follow).
    pub async fn list_models(
        &self,
        after: Option<&str>,
        limit: i64,
    ) -> Result<Page<ModelRecord>, StoreError> {
        let rows: Vec<ModelRow> = sqlx::query_as(
            "SELECT id, name, description, created_at FROM models \
             WHERE ($1 IS NULL OR name > $1) ORDER BY name LIMIT $2",
        )
        .bind(after)
        .bind(limit + 1)
        .fetch_all(&self.pool)
        .await?;
        let page = Page::of_overfetched(rows, limit);
        Ok(Page {
            items: self.with_versions(page.items).await?,
            more: page.more,
        })
    }

    /// The models of `rows` (in the database's order of names) with their versions and
    /// aliases, in two queries: a page holds every model whose name sorts between its first
    /// and its last, in the database's collation (which may not be Rust's byte order).
    async fn with_versions(&self, rows: Vec<ModelRow>) -> Result<Vec<ModelRecord>, StoreError> {
        let (Some(first), Some(last)) = (
            rows.first().map(|r| r.name.as_str()),
            rows.last().map(|r| r.name.as_str()),
        ) else {
            return Ok(Vec::new());
        };
        let versions: Vec<(ModelId, i64, JobId, i64, String)> = sqlx::query_as(
            "SELECT v.model_id, v.version, v.job_id, v.checkpoint_n, v.created_at \
             FROM model_versions v JOIN models m ON m.id = v.model_id \
             WHERE m.name BETWEEN $1 AND $2 ORDER BY v.model_id, v.version",
        )
        .bind(first)
        .bind(last)
        .fetch_all(&self.pool)
        .await?;
        let aliases: Vec<(ModelId, String, i64, String)> = sqlx::query_as(
            "SELECT a.model_id, a.alias, a.version, a.updated_at \
             FROM model_aliases a JOIN models m ON m.id = a.model_id \
             WHERE m.name BETWEEN $1 AND $2 ORDER BY a.model_id, a.alias",
        )
        .bind(first)
        .bind(last)
        .fetch_all(&self.pool)
        .await?;
        let alarmed: Vec<ModelId> = sqlx::query_scalar(
            "SELECT DISTINCT v.model_id \
             FROM model_versions v JOIN models m ON m.id = v.model_id \
             JOIN calibrations c ON c.job_id = v.job_id AND c.checkpoint_n = v.checkpoint_n \
             JOIN monitors mo ON mo.calibration_id = c.id \
             WHERE m.name BETWEEN $1 AND $2 AND mo.alarm_at IS NOT NULL \
             AND c.id = (SELECT MAX(s.id) FROM calibrations s WHERE s.job_id = c.job_id \
                         AND s.checkpoint_n = c.checkpoint_n AND s.status = 'succeeded' \
                         AND s.policy = c.policy)",
        )
        .bind(first)
        .bind(last)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .into_iter()
            .map(|row| ModelRecord {
                alarm: alarmed.contains(&row.id),
                versions: versions
                    .iter()
                    .filter(|v| v.0 == row.id)
                    .map(|v| VersionRecord {
                        version: v.1,
                        job_id: v.2,
                        checkpoint_n: v.3,
                        created_at: v.4.clone(),
                    })
                    .collect(),
                aliases: aliases
                    .iter()
                    .filter(|a| a.0 == row.id)
                    .map(|a| AliasRecord {
                        alias: a.1.clone(),
                        version: a.2,
                        updated_at: a.3.clone(),
                    })
                    .collect(),
                id: row.id,
                name: row.name,
                description: row.description,
                created_at: row.created_at,
            })
            .collect())
    }

    /// Registers checkpoint `checkpoint` of a job (its latest when None) as the model's next
    /// version. The job's row lock is held from the look-up to the insert, so that the
    /// checkpoint retention of a running job cannot prune it in between.
    pub async fn create_version(
        &self,
        name: &str,
        job_id: JobId,
        checkpoint: Option<i64>,
    ) -> Result<Result<VersionRecord, VersionRefused>, StoreError> {
        let mut tx = self.write_transaction().await?;
        let Some(model_id) = lock_model(&mut tx, name, self.is_postgres()).await? else {
            return Ok(Err(VersionRefused::NoModel));
        };
        self.lock_job(&mut tx, job_id).await?;
        let job: Option<JobId> = sqlx::query_scalar("SELECT id FROM jobs WHERE id = $1")
            .bind(job_id)
            .fetch_optional(&mut *tx)
            .await?;
        if job.is_none() {
            return Ok(Err(VersionRefused::NoJob));
        }
        let n: Option<i64> = match checkpoint {
            Some(n) => {
                sqlx::query_scalar("SELECT n FROM checkpoints WHERE job_id = $1 AND n = $2")
                    .bind(job_id)
                    .bind(n)
                    .fetch_optional(&mut *tx)
                    .await?
            }
            None => {
                sqlx::query_scalar("SELECT MAX(n) FROM checkpoints WHERE job_id = $1")
                    .bind(job_id)
                    .fetch_one(&mut *tx)
                    .await?
            }
        };
        let Some(n) = n else {
            return Ok(Err(match checkpoint {
                Some(n) => VersionRefused::NoCheckpoint(n),
                None => VersionRefused::NoCheckpointYet,
            }));
        };
        let version: i64 = sqlx::query_scalar(
            "UPDATE models SET last_version = last_version + 1 WHERE id = $1 \
             RETURNING last_version",
        )
        .bind(model_id)
        .fetch_one(&mut *tx)
        .await?;
        let created_at: String = sqlx::query_scalar(concat!(
            "INSERT INTO model_versions (model_id, version, job_id, checkpoint_n, created_at) \
             VALUES ($1, $2, $3, $4, ",
            now!(),
            ") RETURNING created_at"
        ))
        .bind(model_id)
        .bind(version)
        .bind(job_id)
        .bind(n)
        .fetch_one(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(Ok(VersionRecord {
            version,
            job_id,
            checkpoint_n: n,
            created_at,
        }))
    }

    /// Points `alias` of the model at `version`, creating the alias when new.
    pub async fn set_alias(
        &self,
        name: &str,
        alias: &str,
        version: i64,
    ) -> Result<AliasSet, StoreError> {
        let mut tx = self.write_transaction().await?;
        let Some(model_id) = lock_model(&mut tx, name, self.is_postgres()).await? else {
            return Ok(AliasSet::NoModel);
        };
        let exists: Option<i64> = sqlx::query_scalar(
            "SELECT version FROM model_versions WHERE model_id = $1 AND version = $2",
        )
        .bind(model_id)
        .bind(version)
        .fetch_optional(&mut *tx)
        .await?;
        if exists.is_none() {
            return Ok(AliasSet::NoVersion);
        }
        let previous: Option<i64> = sqlx::query_scalar(
            "SELECT version FROM model_aliases WHERE model_id = $1 AND alias = $2",
        )
        .bind(model_id)
        .bind(alias)
        .fetch_optional(&mut *tx)
        .await?;
        sqlx::query(concat!(
            "INSERT INTO model_aliases (model_id, alias, version, updated_at) VALUES ($1, $2, $3, ",
            now!(),
            ") ON CONFLICT (model_id, alias) DO UPDATE SET version = excluded.version, \
             updated_at = excluded.updated_at"
        ))
        .bind(model_id)
        .bind(alias)
        .bind(version)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(AliasSet::Set { previous })
    }

    /// Removes an alias; false when the model has none of that name.
    pub async fn delete_alias(&self, name: &str, alias: &str) -> Result<bool, StoreError> {
        let deleted = sqlx::query(
            "DELETE FROM model_aliases WHERE alias = $2 \
             AND model_id = (SELECT id FROM models WHERE name = $1)",
        )
        .bind(name)
        .bind(alias)
        .execute(&self.pool)
        .await?
        .rows_affected();
        Ok(deleted > 0)
    }

    /// Removes a version (its checkpoint is then no longer held: it goes with its job's
    /// delete, and a training job's retention prunes it); refused while an alias points at
    /// it, so that a served alias never vanishes with it.
    pub async fn delete_version(
        &self,
        name: &str,
        version: i64,
    ) -> Result<VersionDelete, StoreError> {
        let mut tx = self.write_transaction().await?;
        let Some(model_id) = lock_model(&mut tx, name, self.is_postgres()).await? else {
            return Ok(VersionDelete::NotFound);
        };
        let aliases: Vec<String> = sqlx::query_scalar(
            "SELECT alias FROM model_aliases WHERE model_id = $1 AND version = $2 ORDER BY alias",
        )
        .bind(model_id)
        .bind(version)
        .fetch_all(&mut *tx)
        .await?;
        if !aliases.is_empty() {
            return Ok(VersionDelete::Aliased(aliases));
        }
        let deleted =
            sqlx::query("DELETE FROM model_versions WHERE model_id = $1 AND version = $2")
                .bind(model_id)
                .bind(version)
                .execute(&mut *tx)
                .await?
                .rows_affected();
        tx.commit().await?;
        Ok(if deleted > 0 {
            VersionDelete::Deleted
        } else {
            VersionDelete::NotFound
        })
    }

    /// Removes a model with its versions and aliases; false when there is none of that name.
    pub async fn delete_model(&self, name: &str) -> Result<bool, StoreError> {
        let deleted = sqlx::query("DELETE FROM models WHERE name = $1")
            .bind(name)
            .execute(&self.pool)
            .await?
            .rows_affected();
        Ok(deleted > 0)
    }

    /// The version that `selector` names in the model `name`, if both exist.
    pub async fn resolve_version(
        &self,
        name: &str,
        selector: &VersionSelector,
    ) -> Result<Option<ResolvedVersion>, StoreError> {
        let query = match selector {
            VersionSelector::Latest => {
                sqlx::query_as(concat!(resolve_from!(), " ORDER BY v.version DESC LIMIT 1"))
                    .bind(name)
            }
            VersionSelector::Number(n) => {
                sqlx::query_as(concat!(resolve_from!(), " AND v.version = $2"))
                    .bind(name)
                    .bind(*n)
            }
            VersionSelector::Alias(alias) => sqlx::query_as(concat!(
                resolve_from!(),
                " AND v.version = (SELECT a.version FROM model_aliases a \
                 WHERE a.model_id = m.id AND a.alias = $2)"
            ))
            .bind(name)
            .bind(alias.as_str()),
        };
        let row: Option<(ModelId, i64, JobId, i64)> = query.fetch_optional(&self.pool).await?;
        Ok(row.map(
            |(model_id, version, job_id, checkpoint_n)| ResolvedVersion {
                model_id,
                version,
                job_id,
                checkpoint_n,
            },
        ))
    }

    fn is_postgres(&self) -> bool {
        self.dialect == super::Dialect::Postgres
    }
}

/// The model's id, its row locked for the transaction on PostgreSQL (versions are numbered and
/// aliases moved under it); None when there is no such model.
async fn lock_model(
    tx: &mut sqlx::Transaction<'static, Any>,
    name: &str,
    postgres: bool,
) -> Result<Option<ModelId>, StoreError> {
    let sql = if postgres {
        "SELECT id FROM models WHERE name = $1 FOR UPDATE"
    } else {
        "SELECT id FROM models WHERE name = $1"
    };
    Ok(sqlx::query_scalar(sql)
        .bind(name)
        .fetch_optional(&mut **tx)
        .await?)
}

/// The model versions that hold checkpoints of job `id`, or of sweep `id`'s jobs, as (model
/// name, version): a delete of those jobs is refused while any does.
pub(super) async fn versions_holding(
    tx: &mut sqlx::Transaction<'static, Any>,
    jobs: JobsHeld,
    id: i64,
) -> Result<Vec<(String, i64)>, StoreError> {
    let sql = match jobs {
        JobsHeld::Job => concat!(holding_from!(), " v.job_id = $1 ORDER BY m.name, v.version"),
        JobsHeld::OfSweep => concat!(
            holding_from!(),
            " v.job_id IN (SELECT id FROM jobs WHERE sweep_id = $1) ORDER BY m.name, v.version"
        ),
    };
    Ok(sqlx::query_as(sql).bind(id).fetch_all(&mut **tx).await?)
}

/// Whose jobs [`versions_holding`] looks at: one job's, or a sweep's.
#[derive(Debug, Clone, Copy)]
pub(super) enum JobsHeld {
    Job,
    OfSweep,
}

#[derive(sqlx::FromRow)]
struct ModelRow {
    id: ModelId,
    name: String,
    description: Option<String>,
    created_at: String,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::StoreOptions;
    use crate::store::jobs::DeleteOutcome;
    use crate::store::testing::{checkpoint, store_with_a_running_job};

    /// A version's checkpoint outlives the retention and the job's delete; versions are
    /// numbered without reuse, aliases resolve and move, and an aliased version stays.
    #[tokio::test]
    async fn a_version_pins_its_checkpoint_and_an_alias_names_a_version() {
        let options = StoreOptions {
            keep_checkpoints: 1,
            ..StoreOptions::default()
        };
        let (store, job, lease, _dir) = store_with_a_running_job(options).await;
        assert!(store.create_model("m", Some("d")).await.unwrap().is_some());
        assert!(
            store.create_model("m", None).await.unwrap().is_none(),
            "taken"
        );
        assert_eq!(
            store.create_version("m", job, None).await.unwrap(),
            Err(VersionRefused::NoCheckpointYet)
        );
        assert_eq!(
            store.create_version("x", job, None).await.unwrap(),
            Err(VersionRefused::NoModel)
        );
        assert_eq!(
            store.create_version("m", JobId(999), None).await.unwrap(),
            Err(VersionRefused::NoJob)
        );
        store
            .record_progress(lease, &[], 0.0, Some(checkpoint(1)))
            .await
            .unwrap();
        let first = store.create_version("m", job, None).await.unwrap().unwrap();
        assert_eq!((first.version, first.checkpoint_n), (1, 1));
        for step in 2..=4 {
            store
                .record_progress(lease, &[], 0.0, Some(checkpoint(step)))
                .await
                .unwrap();
        }
        let kept: Vec<i64> = store
            .checkpoints(job)
            .await
            .unwrap()
            .iter()
            .map(|c| c.n)
            .collect();
        assert_eq!(kept, [1, 4], "the newest, and the one version 1 holds");
        assert_eq!(
            store.create_version("m", job, Some(2)).await.unwrap(),
            Err(VersionRefused::NoCheckpoint(2))
        );
        let second = store
            .create_version("m", job, Some(4))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(second.version, 2);

        let resolved = |selector: VersionSelector| {
            let store = store.clone();
            async move {
                store
                    .resolve_version("m", &selector)
                    .await
                    .unwrap()
                    .map(|v| (v.version, v.checkpoint_n))
            }
        };
        assert_eq!(resolved(VersionSelector::Latest).await, Some((2, 4)));
        assert_eq!(resolved(VersionSelector::Number(1)).await, Some((1, 1)));
        assert_eq!(resolved(VersionSelector::Number(3)).await, None);
        let champion = || VersionSelector::Alias("champion".into());
        assert_eq!(resolved(champion()).await, None);
        assert_eq!(
            store.set_alias("m", "champion", 1).await.unwrap(),
            AliasSet::Set { previous: None }
        );
        assert_eq!(resolved(champion()).await, Some((1, 1)));
        assert_eq!(
            store.set_alias("m", "champion", 2).await.unwrap(),
            AliasSet::Set { previous: Some(1) }
        );
        assert_eq!(resolved(champion()).await, Some((2, 4)));
        assert_eq!(
            store.set_alias("m", "champion", 7).await.unwrap(),
            AliasSet::NoVersion
        );
        assert_eq!(
            store.delete_version("m", 2).await.unwrap(),
            VersionDelete::Aliased(vec!["champion".into()])
        );
        assert_eq!(
            store.delete_version("m", 1).await.unwrap(),
            VersionDelete::Deleted
        );
        assert_eq!(
            store.delete_version("m", 1).await.unwrap(),
            VersionDelete::NotFound
        );
        let third = store.create_version("m", job, None).await.unwrap().unwrap();
        assert_eq!(
            third.version, 3,
            "a deleted version's number is not given again"
        );
        let model = store.model("m").await.unwrap().unwrap();
        assert_eq!(model.description.as_deref(), Some("d"));
        assert_eq!(
            model.versions.iter().map(|v| v.version).collect::<Vec<_>>(),
            [2, 3]
        );
        assert_eq!(model.aliases.len(), 1);

        let ended = crate::agent::trainer::TrainResult::default();
        store.end_training(lease, &ended, None).await.unwrap();
        assert_eq!(
            store.delete_job(job).await.unwrap(),
            Some(DeleteOutcome::HeldByModels(vec![
                ("m".into(), 2),
                ("m".into(), 3)
            ]))
        );
        assert!(store.delete_model("m").await.unwrap());
        assert!(!store.delete_model("m").await.unwrap());
        assert_eq!(
            store.delete_job(job).await.unwrap(),
            Some(DeleteOutcome::Deleted)
        );
    }

    #[tokio::test]
    async fn models_list_by_name_in_pages() {
        let (store, _, _, _dir) = store_with_a_running_job(StoreOptions::default()).await;
        for name in ["c", "a", "b"] {
            store.create_model(name, None).await.unwrap();
        }
        let first = store.list_models(None, 2).await.unwrap();
        let names = |page: &Page<ModelRecord>| {
            page.items
                .iter()
                .map(|m| m.name.clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(names(&first), ["a", "b"]);
        assert!(first.more);
        let rest = store.list_models(Some("b"), 2).await.unwrap();
        assert_eq!(names(&rest), ["c"]);
        assert!(!rest.more);
    }
}
