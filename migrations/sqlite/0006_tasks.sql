-- One leased queue for every kind of work (src/store/queue.rs): a task is a training of a job
-- (`train`) or a certification of one of its checkpoints (`certify`). The leases move here
-- from the jobs and calibrations tables, which keep what the API shows (status, attempts, the
-- worker that claimed it last, the results); a task's row lives while its work is queued or
-- running and goes in the transaction that records the work's end.
CREATE TABLE tasks (
    id               INTEGER PRIMARY KEY AUTOINCREMENT,
    kind             TEXT    NOT NULL CHECK (kind IN ('train', 'certify')),
    -- Claims take the lowest first, then the oldest: certifications (short, and someone waits
    -- for each) before trainings.
    priority         INTEGER NOT NULL,
    job_id           INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    calibration_id   INTEGER REFERENCES calibrations (id) ON DELETE CASCADE,
    -- 1: a stage of its job (its training, its own certification at the end): the job's status
    -- follows the task's, and a cancel of the job stops it. 0: a certification asked for over
    -- the API.
    job_stage        INTEGER NOT NULL,
    status           TEXT    NOT NULL CHECK (status IN ('queued', 'running')),
    -- Raised by every claim: the lease's fencing token. Each write of a worker names the
    -- attempt it claimed, so one that lost its lease writes nothing more.
    attempt          INTEGER NOT NULL DEFAULT 0,
    -- Times it was found running with its lease ended (its process died): at --max-attempts
    -- it ends failed instead of being requeued again.
    crashes          INTEGER NOT NULL DEFAULT 0,
    worker_id        TEXT,
    lease_expires_at TEXT,
    created_at       TEXT    NOT NULL,
    CHECK ((kind = 'certify') = (calibration_id IS NOT NULL))
);
CREATE INDEX tasks_by_status ON tasks (status, priority, id);
CREATE INDEX tasks_by_job ON tasks (job_id);

-- The work the older queues held. A job's own certification that was queued or running then
-- belongs to its job's next attempt, which finds the row again when its training ends.
INSERT INTO tasks (kind, priority, job_id, job_stage, status, attempt, crashes, worker_id,
                   lease_expires_at, created_at)
    SELECT 'train', 1, id, 1, status, attempts, crashes, worker_id, lease_expires_at, created_at
    FROM jobs WHERE status IN ('queued', 'running') ORDER BY id;
INSERT INTO tasks (kind, priority, job_id, calibration_id, job_stage, status, attempt, crashes,
                   worker_id, lease_expires_at, created_at)
    SELECT 'certify', 0, job_id, id, 0, status, attempts, crashes, worker_id, lease_expires_at,
           created_at
    FROM calibrations WHERE status IN ('queued', 'running') AND at_job_end = 0 ORDER BY id;

ALTER TABLE jobs DROP COLUMN lease_expires_at;
ALTER TABLE jobs DROP COLUMN crashes;
ALTER TABLE calibrations DROP COLUMN lease_expires_at;
ALTER TABLE calibrations DROP COLUMN crashes;
