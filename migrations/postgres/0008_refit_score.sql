-- As migrations/sqlite/0011_refit_score.sql: the refit score joins the allowed scores.
ALTER TABLE calibrations DROP CONSTRAINT calibrations_score_check;
ALTER TABLE calibrations ADD CONSTRAINT calibrations_score_check
    CHECK (score IN ('sigma', 'constant', 'refit', 'auto'));
