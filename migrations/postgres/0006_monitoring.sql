-- Monitoring: as migrations/sqlite/0009_monitoring.sql.
CREATE TABLE feedback (
    prediction_id   TEXT   PRIMARY KEY,
    calibration_id  BIGINT NOT NULL REFERENCES calibrations (id) ON DELETE CASCADE,
    realized_return DOUBLE PRECISION NOT NULL,
    score           DOUBLE PRECISION NOT NULL,
    p_value         DOUBLE PRECISION NOT NULL,
    covered         BIGINT NOT NULL,
    created_at      TEXT   NOT NULL
);
CREATE INDEX feedback_by_score ON feedback (calibration_id, score);

CREATE TABLE monitors (
    calibration_id BIGINT PRIMARY KEY REFERENCES calibrations (id) ON DELETE CASCADE,
    n              BIGINT NOT NULL,
    covered        BIGINT NOT NULL,
    martingale     TEXT   NOT NULL,
    alarm_at       BIGINT,
    updated_at     TEXT   NOT NULL
);
