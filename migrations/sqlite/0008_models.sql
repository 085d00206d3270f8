-- Named models (src/store/models.rs): a stable name to query while newer runs train. A version
-- pins one stored checkpoint (and so its calibrations, which go with their checkpoint): the
-- checkpoint retention skips it and a job's delete is refused while a version holds it. An
-- alias (`champion`) points at one version of its model and can be moved.
CREATE TABLE models (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    name        TEXT    NOT NULL UNIQUE,
    description TEXT,
    created_at  TEXT    NOT NULL,
    -- The highest version the model ever had, so that a deleted version's number is never
    -- given again.
    last_version INTEGER NOT NULL DEFAULT 0
);

CREATE TABLE model_versions (
    model_id     INTEGER NOT NULL REFERENCES models (id) ON DELETE CASCADE,
    -- 1, 2, ... within the model, never reused.
    version      INTEGER NOT NULL,
    job_id       INTEGER NOT NULL,
    checkpoint_n INTEGER NOT NULL,
    created_at   TEXT    NOT NULL,
    PRIMARY KEY (model_id, version),
    FOREIGN KEY (job_id, checkpoint_n) REFERENCES checkpoints (job_id, n)
);
CREATE INDEX model_versions_by_checkpoint ON model_versions (job_id, checkpoint_n);

CREATE TABLE model_aliases (
    model_id   INTEGER NOT NULL,
    alias      TEXT    NOT NULL,
    version    INTEGER NOT NULL,
    updated_at TEXT    NOT NULL,
    PRIMARY KEY (model_id, alias),
    FOREIGN KEY (model_id, version) REFERENCES model_versions (model_id, version) ON DELETE CASCADE
);
