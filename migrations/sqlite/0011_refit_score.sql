-- The refit score (agent::score::ScoreChoice::Refit) joins the allowed scores. SQLite cannot
-- change a CHECK in place: the column is renamed, a new one with the wider CHECK takes its
-- values, and the old one (whose CHECK is its own) is dropped.
ALTER TABLE calibrations RENAME COLUMN score TO score_before_refit;
ALTER TABLE calibrations ADD COLUMN score TEXT NOT NULL DEFAULT 'sigma'
    CHECK (score IN ('sigma', 'constant', 'refit', 'auto'));
UPDATE calibrations SET score = score_before_refit;
ALTER TABLE calibrations DROP COLUMN score_before_refit;
