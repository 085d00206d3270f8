-- As migrations/sqlite/0010_certified_policy.sql.
ALTER TABLE calibrations ADD COLUMN policy TEXT NOT NULL DEFAULT 'sampled'
    CHECK (policy IN ('sampled', 'greedy'));
ALTER TABLE calibrations ADD COLUMN groups TEXT;
ALTER TABLE calibrations ADD COLUMN score TEXT NOT NULL DEFAULT 'sigma'
    CHECK (score IN ('sigma', 'constant', 'auto'));
