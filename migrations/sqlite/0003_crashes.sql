-- Times a job (or a calibration) was found running by a starting server, i.e. its process died
-- under it: at --max-attempts such interruptions it ends failed instead of being requeued
-- again (a job that kills its server would otherwise crash-loop it forever).
ALTER TABLE jobs ADD COLUMN crashes INTEGER NOT NULL DEFAULT 0;
ALTER TABLE calibrations ADD COLUMN crashes INTEGER NOT NULL DEFAULT 0;
