-- Successive halving's decisions (experiments::sweep::EarlyStopping, store/sweeps.rs): one row
-- per configuration still running at a rung, once the rung is decided, with its mean
-- evaluation reward over seeds there (NULL: no seed reached it) and whether it went on.
CREATE TABLE sweep_rungs (
    sweep_id   INTEGER NOT NULL REFERENCES sweeps (id) ON DELETE CASCADE,
    -- The rung's index in the spec's rungs.
    rung       INTEGER NOT NULL,
    config     INTEGER NOT NULL,
    score      REAL,
    kept       INTEGER NOT NULL CHECK (kept IN (0, 1)),
    decided_at TEXT    NOT NULL,
    PRIMARY KEY (sweep_id, rung, config)
);

-- A sweep job that reached a rung not yet decided waits, queued, for the decision: the claim
-- skips it, so that the others reach the rung (its checkpoint at a rollout boundary resumes
-- it exactly). NULL: not held.
ALTER TABLE jobs ADD COLUMN held_at_rung INTEGER;
