# Scale-out on one host or as a template for many: PostgreSQL, one API process and N worker
# processes, all from this repository's Dockerfile.
#
#   CP_PPO_API_TOKEN=$(openssl rand -hex 24) docker compose up --build --scale worker=4
#
# The API answers on port 8080 (send the token as `Authorization: Bearer ...`); workers can be
# added or removed at any time: a removed worker checkpoints its jobs back into the queue, and
# the job of a worker that dies resumes elsewhere once its lease has ended.
name: cp-ppo

x-database: &database
  CP_PPO_DATABASE: postgres://cp_ppo:cp_ppo@db:5432/cp_ppo

services:
  db:
    image: postgres:15
    environment:
      POSTGRES_USER: cp_ppo
      POSTGRES_PASSWORD: cp_ppo
      POSTGRES_DB: cp_ppo
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      # Over TCP: on a fresh volume the image's set-up server answers on the socket only.
      test: ["CMD-SHELL", "pg_isready -h 127.0.0.1 -U cp_ppo -d cp_ppo"]
      interval: 2s
      timeout: 5s
      retries: 30

  api:
    build: .
    image: cp-ppo
    command: ["serve", "--workers", "0"]
    restart: on-failure
    environment:
      <<: *database
      CP_PPO_API_TOKEN: ${CP_PPO_API_TOKEN:?set CP_PPO_API_TOKEN to the token clients send}
    ports:
      - "8080:8080"
    depends_on:
      db:
        condition: service_healthy

  worker:
    image: cp-ppo
    command: ["worker"]
    restart: on-failure
    environment:
      <<: *database
      # One training thread per container; scale with --scale worker=N.
      CP_PPO_WORKERS: "1"
    # Workers answer no HTTP: the image's /health check is the API's.
    healthcheck:
      disable: true
    # SIGTERM checkpoints the running job; give it the shutdown grace and a margin.
    stop_grace_period: 15s
    deploy:
      replicas: 2
    depends_on:
      db:
        condition: service_healthy
      api:
        condition: service_started

volumes:
  pgdata:
