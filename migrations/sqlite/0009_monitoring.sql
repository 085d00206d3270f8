-- Monitoring of certified calibrations in use (src/store/monitoring.rs, agent::monitor):
-- realized returns fed back for served predictions, each scored as the certification scores
-- and given its conformal p-value, and per calibration the test martingale over them. Both go
-- with their calibration.
CREATE TABLE feedback (
    -- The prediction's id as /predict gave it: a feedback posted twice counts once.
    prediction_id   TEXT    PRIMARY KEY,
    calibration_id  INTEGER NOT NULL REFERENCES calibrations (id) ON DELETE CASCADE,
    realized_return REAL    NOT NULL,
    score           REAL    NOT NULL,
    p_value         REAL    NOT NULL,
    -- Inside the interval at the job's alpha (its group's, in a Mondrian certification).
    covered         INTEGER NOT NULL,
    created_at      TEXT    NOT NULL
);
-- The rank of a new score among the earlier ones.
CREATE INDEX feedback_by_score ON feedback (calibration_id, score);

CREATE TABLE monitors (
    calibration_id INTEGER PRIMARY KEY REFERENCES calibrations (id) ON DELETE CASCADE,
    n              INTEGER NOT NULL,
    covered        INTEGER NOT NULL,
    -- agent::monitor::Martingale as JSON: the log-wealth of each bet.
    martingale     TEXT    NOT NULL,
    -- The feedback count at which the martingale first crossed the alarm level; NULL: never.
    alarm_at       INTEGER,
    updated_at     TEXT    NOT NULL
);
