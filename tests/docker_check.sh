#!/usr/bin/env bash
# Checks the Dockerfile where no Docker engine runs: its build command, its base images, and
# that the binary starts the way the image starts it (its ENV, ENTRYPOINT and CMD) and passes
# the image's own HEALTHCHECK command; and that README.md shows the Dockerfile's commands.
# CP_PPO_BIN: the binary to run (default target/release/cp-ppo).
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
dockerfile="$repo/Dockerfile"
bin="${CP_PPO_BIN:-$repo/target/release/cp-ppo}"
failures=0
ok() { echo "docker_check: ok: $*"; }
fail() { echo "docker_check: FAIL: $*" >&2; failures=$((failures + 1)); }

# Prints the arguments of each NAME instruction of the Dockerfile, one a line, with
# continuation lines joined and runs of blanks squeezed.
instructions() {
    python3 - "$dockerfile" "$1" <<'PY'
import re, sys
text = re.sub(r"\\\n", " ", open(sys.argv[1]).read())
for line in text.splitlines():
    name, _, args = line.strip().partition(" ")
    if name.upper() == sys.argv[2]:
        print(" ".join(args.split()))
PY
}

# --- The build: every cargo build is the locked release build, and the lock is current. ---
builds="$(instructions RUN | grep -o 'cargo build[^&;|]*' | sed 's/ *$//' || true)"
if [ -n "$builds" ] && ! grep -qvx 'cargo build --release --locked' <<< "$builds"; then
    ok "every build command is 'cargo build --release --locked' ($(wc -l <<< "$builds") of them)"
else
    fail "build commands are not all 'cargo build --release --locked': ${builds:-none}"
fi
if command -v cargo > /dev/null; then
    host="$(rustc -vV | sed -n 's/^host: //p')"
    if (cd "$repo" && cargo metadata --locked --format-version 1 --filter-platform "$host" > /dev/null 2>&1); then
        ok "Cargo.lock satisfies Cargo.toml, so --locked can build"
    else
        fail "Cargo.lock is out of date with Cargo.toml: 'cargo build --locked' would refuse it"
    fi
fi

# The dependency layer builds against stub sources: every bench Cargo.toml declares needs one,
# or cargo refuses the manifest.
missing=""
for bench in $(sed -n '/^\[\[bench\]\]/,/^name/ s/^name *= *"\(.*\)"/\1/p' "$repo/Cargo.toml"); do
    grep -q "> benches/$bench.rs" "$dockerfile" || missing="$missing $bench"
done
if [ -z "$missing" ]; then
    ok "the dependency layer stubs every bench of Cargo.toml"
else
    fail "the dependency layer has no stub for the benches:$missing"
fi

# --- What the crate reads at compile time (include_str!, include_bytes!, sqlx::migrate!, its
# build script) is
# copied into the build stage and let through by .dockerignore. ---
unshipped="$(python3 - "$repo" "$dockerfile" <<'PY'
import os, re, sys
repo, dockerfile = sys.argv[1], sys.argv[2]
text = re.sub(r"\\\n", " ", open(dockerfile).read())
copied = {l.split()[1].rstrip("/") for l in text.splitlines() if l.strip().upper().startswith("COPY ") and "--from" not in l}
kept = {l.strip()[1:].rstrip("/") for l in open(os.path.join(repo, ".dockerignore")) if l.strip().startswith("!")}
needed = set()
for root, _, files in os.walk(os.path.join(repo, "src")):
    for name in files:
        if not name.endswith(".rs"):
            continue
        path = os.path.join(root, name)
        source = open(path).read()
        for rel in re.findall(r'include_(?:str|bytes)!\(\s*"([^"]+)"', source):
            needed.add(os.path.relpath(os.path.normpath(os.path.join(root, rel)), repo).split(os.sep)[0])
        for rel in re.findall(r'migrate!\(\s*"([^"]+)"', source):
            needed.add(os.path.normpath(rel).split(os.sep)[0])
# A build script runs at compile time too.
if os.path.exists(os.path.join(repo, "build.rs")):
    needed.add("build.rs")
print(" ".join(sorted(d for d in needed if d not in copied or d not in kept)))
PY
)"
if [ -z "$unshipped" ]; then
    ok "every folder the crate reads at compile time is copied into the build and not ignored"
else
    fail "read at compile time but not in the image's build (COPY and !.dockerignore): $unshipped"
fi

# --- Base images: the toolchain of Cargo.toml's rust-version, one Debian release for both. ---
rust_version="$(sed -n 's/^rust-version *= *"\(.*\)"/\1/p' "$repo/Cargo.toml")"
builder="$(instructions FROM | sed -n 1p | cut -d' ' -f1)"
runtime="$(instructions FROM | tail -n 1 | cut -d' ' -f1)"
release="${builder##*-}"
if [ "$builder" = "rust:$rust_version-slim-$release" ] && [ "$runtime" = "debian:$release-slim" ]; then
    ok "builder $builder and runtime $runtime: Rust $rust_version, both on Debian $release"
else
    fail "builder $builder / runtime $runtime: want rust:$rust_version-slim-R and debian:R-slim"
fi
user="$(instructions USER | tail -n 1)"
if [ -n "$user" ] && [ "$user" != root ] && [ "${user%%:*}" != 0 ]; then
    ok "runs as the non-root user $user"
else
    fail "the image runs as root"
fi

# --- Start the binary as the image does. ---
declare -A env=()
for pair in $(instructions ENV); do env["${pair%%=*}"]="${pair#*=}"; done
port="$(instructions EXPOSE | sed -n 1p)"
volume="$(instructions VOLUME | sed -n 1p)"
if [ "${env[CP_PPO_ADDR]:-}" = "0.0.0.0:$port" ] && [[ "${env[CP_PPO_DATABASE]:-}" == "sqlite://$volume/"* ]]; then
    ok "CP_PPO_ADDR listens on the exposed port $port; CP_PPO_DATABASE is in the volume $volume"
else
    fail "CP_PPO_ADDR=${env[CP_PPO_ADDR]:-} CP_PPO_DATABASE=${env[CP_PPO_DATABASE]:-}: want 0.0.0.0:$port and a file in $volume"
fi
command_line="$(python3 -c 'import json, sys; print(" ".join(json.loads(sys.argv[1]) + json.loads(sys.argv[2])))' \
    "$(instructions ENTRYPOINT)" "$(instructions CMD)")"
health="$(instructions HEALTHCHECK | sed 's/.*CMD //')"

data="$(mktemp -d)"
free_port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
# Here only loopback: the image's 0.0.0.0:PORT becomes 127.0.0.1 on a free port, and its
# volume a temp folder; everything else is the image's.
export CP_PPO_ADDR="127.0.0.1:$free_port"
export CP_PPO_DATABASE="${env[CP_PPO_DATABASE]/$volume/$data}"
export CP_PPO_WORKERS=1
# shellcheck disable=SC2086 # the image's ENTRYPOINT + CMD, word by word
"$bin" ${command_line#* } > "$data/server.log" 2>&1 &
server=$!
trap 'kill "$server" 2> /dev/null; wait "$server" 2> /dev/null; rm -rf "$data"' EXIT
healthy=0
for _ in $(seq 100); do
    if sh -c "$health" > /dev/null 2>&1; then healthy=1; break; fi
    kill -0 "$server" 2> /dev/null || break
    sleep 0.1
done
if [ "$healthy" = 1 ] && [ -f "${CP_PPO_DATABASE#sqlite://}" ]; then
    ok "'$command_line' with the image's ENV answers its HEALTHCHECK ($health) and created its database"
else
    fail "'$command_line' did not pass the HEALTHCHECK '$health':"
    cat "$data/server.log" >&2
fi

# --- README.md shows the commands the Dockerfile's header gives. ---
while read -r line; do
    if grep -qF -- "$line" "$repo/README.md"; then ok "README.md shows '$line'"; else fail "README.md lacks '$line'"; fi
done < <(sed -n 's/^#  *\(docker .*\)/\1/p' "$dockerfile")

if [ "$failures" -ne 0 ]; then
    echo "docker_check: $failures check(s) failed" >&2
    exit 1
fi
echo "docker_check: all checks passed"
