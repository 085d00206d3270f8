# The cp-ppo service in a container:
#   docker build -t cp-ppo .
#   docker run -d --name cp-ppo -p 8080:8080 -v cp-ppo-data:/data cp-ppo
# Configuration by environment variables (each is also a `cp-ppo serve` flag): CP_PPO_ADDR and
# CP_PPO_DATABASE are set below; CP_PPO_WORKERS (default: the number of cores) and
# CP_PPO_API_TOKEN (a secret: pass it at run time, never bake it in) are passed with -e; without a
# token the server, listening on 0.0.0.0, generates one and prints it (docker logs).
# tests/docker_check.sh checks this file against the binary and the README.

# The builder's Debian release matches the runtime's, so the binary finds the same glibc.
FROM rust:1.95-slim-bookworm AS builder
WORKDIR /build
# The Box2D engine (C++, in the wrapped2d crate) builds with g++ through crates/box2d-cmake
# (no cmake); the rust image already has it, named here because the build needs it.
RUN apt-get update \
    && apt-get install -y --no-install-recommends g++ \
    && rm -rf /var/lib/apt/lists/*

# Dependencies first, built against stub sources: this layer is reused until Cargo.toml,
# Cargo.lock or the patched crates change, so editing src/ recompiles only the crate itself.
COPY Cargo.toml Cargo.lock ./
COPY crates crates
RUN mkdir -p src benches \
    && echo 'fn main() {}' > src/main.rs \
    && touch src/lib.rs \
    && echo 'fn main() {}' > benches/training.rs \
    && echo 'fn main() {}' > benches/envs.rs \
    && echo 'fn main() {}' > benches/certification.rs \
    && cargo build --release --locked \
    && rm -rf src benches

# Read at compile time: the migrations by sqlx::migrate! (build.rs rebuilds the crate when they
# change), the dashboard and the experiments' sweep specs by include_str!.
COPY build.rs build.rs
COPY migrations migrations
COPY dashboard dashboard
COPY specs specs
COPY benches benches
COPY src src
# COPY keeps the build context's mtimes, older than the stub build: touch, so cargo rebuilds.
RUN touch src/main.rs src/lib.rs \
    && cargo build --release --locked

FROM debian:bookworm-slim
# curl, for the HEALTHCHECK only; libstdc++6 (already in the base image, named because the
# bundled C++ Box2D engine links to it).
RUN apt-get update \
    && apt-get install -y --no-install-recommends curl libstdc++6 \
    && rm -rf /var/lib/apt/lists/*
RUN useradd --system --uid 10001 --user-group --home-dir /data --shell /usr/sbin/nologin cp-ppo \
    && mkdir /data \
    && chown cp-ppo:cp-ppo /data
COPY --from=builder /build/target/release/cp-ppo /usr/local/bin/cp-ppo

ENV CP_PPO_ADDR=0.0.0.0:8080 \
    CP_PPO_DATABASE=sqlite:///data/cp-ppo.db
USER cp-ppo
WORKDIR /data
# The SQLite file (with its WAL) lives here: a volume keeps jobs, metrics and checkpoints
# across container restarts, and a restart resumes interrupted jobs from them.
VOLUME /data
EXPOSE 8080
# The port is read from CP_PPO_ADDR, so overriding it keeps the check right.
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
    CMD curl -fsS "http://127.0.0.1:${CP_PPO_ADDR##*:}/health" || exit 1
# cp-ppo runs as PID 1 and handles SIGTERM itself: running jobs checkpoint before it exits.
ENTRYPOINT ["cp-ppo"]
CMD ["serve"]
