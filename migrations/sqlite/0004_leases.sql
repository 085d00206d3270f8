-- Leases: a claimed job or calibration records the worker that holds it and until when. The
-- worker renews the lease while it runs (every flush and a heartbeat); only a running row whose
-- lease has ended (its process died, or lost the database) is requeued, by whichever process
-- notices. `attempts`, raised by every claim, is the lease's fencing token: each write of a
-- worker names the attempt it claimed, so one that lost its lease writes nothing more.
-- A row running from before this migration has no lease: it counts as ended.
ALTER TABLE jobs ADD COLUMN worker_id TEXT;
-- Timestamps in the store's format (RFC 3339 UTC with milliseconds), which sorts as time.
ALTER TABLE jobs ADD COLUMN lease_expires_at TEXT;
ALTER TABLE calibrations ADD COLUMN worker_id TEXT;
ALTER TABLE calibrations ADD COLUMN lease_expires_at TEXT;
