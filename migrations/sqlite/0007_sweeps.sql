-- Sweeps (src/store/sweeps.rs): a spec of configurations x seeds, whose jobs are ordinary jobs
-- that name their sweep and their configuration. A sweep's status and progress are its jobs';
-- what it stores of its own is the spec as posted, the claim's concurrency limit and its
-- cancel.
CREATE TABLE sweeps (
    id               INTEGER PRIMARY KEY AUTOINCREMENT,
    name             TEXT    NOT NULL,
    -- The SweepSpec as posted, as JSON.
    spec             TEXT    NOT NULL,
    configs          INTEGER NOT NULL,
    -- Most of its trainings running at once; NULL: no limit.
    max_concurrency  INTEGER,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    created_at       TEXT    NOT NULL
);

ALTER TABLE jobs ADD COLUMN sweep_id INTEGER REFERENCES sweeps (id);
-- The job's configuration: its index in the sweep's expansion.
ALTER TABLE jobs ADD COLUMN sweep_config INTEGER;
CREATE INDEX jobs_by_sweep ON jobs (sweep_id, sweep_config);
