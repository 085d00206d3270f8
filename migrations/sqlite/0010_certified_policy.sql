-- What a certification certifies besides its episodes: the policy it plays
-- (agent::certify::CertifiedPolicy: 'sampled', as every certification before it was kept, or
-- 'greedy'), and for a Mondrian certification its groups (agent::mondrian::Groups as JSON;
-- NULL: one q-hat for all states), and the conformal score it serves (agent::score::ScoreChoice).
ALTER TABLE calibrations ADD COLUMN policy TEXT NOT NULL DEFAULT 'sampled'
    CHECK (policy IN ('sampled', 'greedy'));
ALTER TABLE calibrations ADD COLUMN groups TEXT;
ALTER TABLE calibrations ADD COLUMN score TEXT NOT NULL DEFAULT 'sigma'
    CHECK (score IN ('sigma', 'constant', 'auto'));
