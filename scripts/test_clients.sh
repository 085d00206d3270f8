#!/usr/bin/env bash
# The tests around the service beyond a plain `cargo test`: the generated clients are in sync
# with openapi/openapi.json, the Python and TypeScript clients and the dashboard against a real
# `cp-ppo serve`, the Dockerfile, and the store, service and process tests again on PostgreSQL
# (a throwaway cluster the tests start). Installs what they need when it is missing (Debian
# packages, a Python venv outside the repo, npm packages from the lockfiles), then prints one
# line per suite and a closing 'N passed, M failed'; exits non-zero on any failure.
#
#   CP_PPO_BIN      the binary under test (default: $CARGO_TARGET_DIR or target, /release/cp-ppo,
#                   built with `cargo build --release` when missing)
#   CP_PPO_PY_VENV  the Python venv (default /var/tmp/cp-ppo-venv)
set -uo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
venv="${CP_PPO_PY_VENV:-/var/tmp/cp-ppo-venv}"
export CP_PPO_PY_VENV="$venv"
export CP_PPO_BIN="${CP_PPO_BIN:-${CARGO_TARGET_DIR:-$repo/target}/release/cp-ppo}"
# The servers under test take their configuration from the tests' flags alone.
unset CP_PPO_ADDR CP_PPO_DATABASE CP_PPO_WORKERS CP_PPO_API_TOKEN CP_PPO_MAX_QUEUED

die() {
    echo "test_clients: $*" >&2
    echo "0 passed, 1 failed"
    exit 1
}

# ---- Installs, each only when missing. ----
apt_updated=0
apt_install() {
    if [ "$apt_updated" = 0 ]; then
        apt-get update -qq || die "apt-get update failed"
        apt_updated=1
    fi
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" > /dev/null \
        || die "apt-get install $* failed"
}
[ -x /usr/bin/chromium ] || apt_install chromium
command -v curl > /dev/null || apt_install curl
command -v python3 > /dev/null || apt_install python3
command -v node > /dev/null || apt_install nodejs npm
# The PostgreSQL server (Debian puts its programs in /usr/lib/postgresql/<version>/bin).
command -v initdb > /dev/null || ls /usr/lib/postgresql/*/bin/initdb > /dev/null 2>&1 \
    || apt_install postgresql
# import.meta.dirname and playwright-core need Node 20.
[ "$(node -p 'process.versions.node.split(".")[0]')" -ge 20 ] || die "Node $(node --version) is too old: 20 or newer needed"

# A stamp of the requirements (or lockfile) it was made from tells whether an install is current.
current() { [ -f "$2" ] && [ "$(sha256sum < "$1")" = "$(cat "$2")" ]; }

requirements="$repo/clients/python/requirements.txt"
if ! current "$requirements" "$venv/.cp-ppo-requirements"; then
    if [ ! -x "$venv/bin/python" ]; then
        # Debian's python3 makes venvs only with python3-venv.
        python3 -m venv "$venv" 2> /dev/null || { apt_install python3-venv && python3 -m venv "$venv"; } \
            || die "cannot create the venv $venv"
    fi
    "$venv/bin/pip" install -q --disable-pip-version-check -r "$requirements" || die "pip install failed"
    sha256sum < "$requirements" > "$venv/.cp-ppo-requirements"
fi

for package in clients/typescript tests/dashboard; do
    if ! current "$repo/$package/package-lock.json" "$repo/$package/node_modules/.cp-ppo-lock"; then
        (cd "$repo/$package" && npm ci --no-audit --no-fund --loglevel=error) || die "npm ci in $package failed"
        sha256sum < "$repo/$package/package-lock.json" > "$repo/$package/node_modules/.cp-ppo-lock"
    fi
done

if [ ! -x "$CP_PPO_BIN" ]; then
    (cd "$repo" && cargo build --release) || die "cargo build --release failed"
    [ -x "$CP_PPO_BIN" ] || die "no binary at $CP_PPO_BIN"
fi

# ---- The suites. ----
passed=0
failed=0
failures=()
suite() {
    local name="$1"
    shift
    echo "=== $name"
    local start=$SECONDS
    if "$@"; then
        passed=$((passed + 1))
        echo "=== $name: ok ($((SECONDS - start)) s)"
    else
        failed=$((failed + 1))
        failures+=("$name")
        echo "=== $name: FAILED ($((SECONDS - start)) s)"
    fi
}

suite "generated clients match the spec" "$repo/clients/check.sh"
suite "python client" bash -c "cd '$repo/clients/python' && '$venv/bin/pytest' -q -p no:cacheprovider"
suite "typescript client" bash -c "cd '$repo/clients/typescript' && npm test --silent"
suite "dashboard in chromium" bash -c "cd '$repo/tests/dashboard' && npm test --silent"
suite "dockerfile" "$repo/tests/docker_check.sh"
suite "certified intervals against the real Gymnasium" "$repo/scripts/gymnasium_check.sh"
suite "schemathesis over the OpenAPI document" "$repo/scripts/schemathesis_check.sh"
# The same release build as the plain `cargo test --release` before it: nothing is recompiled.
suite "store, service and processes on PostgreSQL" bash -c "cd '$repo' && \
    CP_PPO_TEST_POSTGRES=1 cargo test --release -q --lib -- store:: worker:: && \
    CP_PPO_TEST_POSTGRES=1 cargo test --release -q --test service --test recovery"

[ "$failed" -eq 0 ] || echo "test_clients: failed: ${failures[*]}"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
