-- Remote envs (docs/ENV_PROTOCOL.md): a user's env behind an env server, registered by name.
-- `registration` is the JSON of env::remote::Registration (address, the spaces the server
-- reported, the time limit). A job names the env by `name`; jobs.env keeps naming it, so a
-- registration is not deleted while a job refers to it.
CREATE TABLE remote_envs (
    name         TEXT PRIMARY KEY,
    registration TEXT NOT NULL,
    created_at   TEXT NOT NULL
);
