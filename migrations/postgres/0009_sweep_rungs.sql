-- As migrations/sqlite/0012_sweep_rungs.sql.
CREATE TABLE sweep_rungs (
    sweep_id   BIGINT           NOT NULL REFERENCES sweeps (id) ON DELETE CASCADE,
    rung       BIGINT           NOT NULL,
    config     BIGINT           NOT NULL,
    score      DOUBLE PRECISION,
    kept       BIGINT           NOT NULL CHECK (kept IN (0, 1)),
    decided_at TEXT             NOT NULL,
    PRIMARY KEY (sweep_id, rung, config)
);

ALTER TABLE jobs ADD COLUMN held_at_rung BIGINT;
