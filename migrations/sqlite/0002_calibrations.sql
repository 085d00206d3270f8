-- Certified calibrations (agent::certify): one row per certification of a stored checkpoint,
-- a job's own (taken when its training ends) or one asked for with POST /jobs/{id}/calibrations.

CREATE TABLE calibrations (
    id            INTEGER PRIMARY KEY AUTOINCREMENT,
    job_id        INTEGER NOT NULL,
    checkpoint_n  INTEGER NOT NULL,
    status        TEXT    NOT NULL
                  CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    -- 1: the job's own certification of its final checkpoint, which the job's worker runs before
    -- the job succeeds; 0: asked for over the API, claimed by any idle worker.
    at_job_end    INTEGER NOT NULL,
    episodes      INTEGER NOT NULL,
    test_episodes INTEGER NOT NULL,
    -- The u64 seed's bits as an i64.
    seed          INTEGER NOT NULL,
    episodes_done INTEGER NOT NULL DEFAULT 0,
    -- Once succeeded: the certification read at the job's alpha with its cost (small, listed
    -- with every job), and the Certification itself (every drawn state, read to serve).
    summary       TEXT,
    result        TEXT,
    error         TEXT,
    attempts      INTEGER NOT NULL DEFAULT 0,
    created_at    TEXT    NOT NULL,
    started_at    TEXT,
    finished_at   TEXT,
    updated_at    TEXT    NOT NULL,
    FOREIGN KEY (job_id, checkpoint_n) REFERENCES checkpoints (job_id, n) ON DELETE CASCADE
);
CREATE INDEX calibrations_by_checkpoint ON calibrations (job_id, checkpoint_n, status, id);
CREATE INDEX calibrations_by_status ON calibrations (status, at_job_end, id);
