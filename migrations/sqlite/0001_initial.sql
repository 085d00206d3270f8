-- Jobs, their metric history, checkpoints and idempotency keys. Append-only: later changes go
-- in new migration files.

CREATE TABLE jobs (
    id               INTEGER PRIMARY KEY AUTOINCREMENT,
    status           TEXT    NOT NULL
                     CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    env              TEXT    NOT NULL,
    algorithm        TEXT    NOT NULL,
    -- The fully resolved TrainConfig as JSON.
    config           TEXT    NOT NULL,
    total_steps      INTEGER NOT NULL,
    steps_done       INTEGER NOT NULL DEFAULT 0,
    -- Training seconds so far (evaluation excluded), for the ETA.
    train_seconds    REAL    NOT NULL DEFAULT 0,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    -- The latest metric point and the final TrainResult, as JSON.
    latest_metrics   TEXT,
    result           TEXT,
    error            TEXT,
    attempts         INTEGER NOT NULL DEFAULT 0,
    created_at       TEXT    NOT NULL,
    started_at       TEXT,
    finished_at      TEXT,
    updated_at       TEXT    NOT NULL
);
CREATE INDEX jobs_by_status ON jobs (status, id);
CREATE INDEX jobs_by_env ON jobs (env, id);

-- One row per update of a job: the MetricPoint as JSON, keyed by its step.
CREATE TABLE metrics (
    job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    step   INTEGER NOT NULL,
    point  TEXT    NOT NULL,
    PRIMARY KEY (job_id, step)
) WITHOUT ROWID;

CREATE TABLE checkpoints (
    job_id      INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    -- 1, 2, ... in the order they were taken.
    n           INTEGER NOT NULL,
    step        INTEGER NOT NULL,
    eval_reward REAL,
    created_at  TEXT    NOT NULL,
    data        BLOB    NOT NULL,
    PRIMARY KEY (job_id, n)
);

CREATE TABLE idempotency_keys (
    key          TEXT    PRIMARY KEY,
    -- Hash of the request body: the same key with another body is refused.
    request_hash TEXT    NOT NULL,
    job_id       INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    created_at   TEXT    NOT NULL
);
