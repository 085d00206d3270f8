-- The policy a certification plays (agent::certify::CertifiedPolicy): 'sampled' (every
-- certification before it was kept) or 'greedy'.
ALTER TABLE calibrations ADD COLUMN policy TEXT NOT NULL DEFAULT 'sampled'
    CHECK (policy IN ('sampled', 'greedy'));
