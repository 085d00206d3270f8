#!/usr/bin/env bash
# The env-server protocol's cost: env steps per second of `cp-ppo env bench` (the Rust client,
# stepping the envs as a training run does) through `python -m cp_ppo_client.env_server`,
# against Gymnasium's in-process SyncVectorEnv (benches/gym_vector_speed.py), measured in the
# same run, alternating ROUNDS rounds of each, and their medians' ratio (goal <= 1.25).
#
#   benches/env_protocol.sh [ENV_ID] [N_ENVS]      (defaults: CartPole-v1, 8)
#
# Also prints where a protocol env step's time goes, roughly, from CPU times (no hook in the
# server): the env server's CPU per env step (/proc/PID/stat), of it the stepping of the envs
# alone (the same envs stepped bare in one Python loop, without the server's wrappers, for
# 1.5 s of CPU time after each round), the rest being frame handling (decoding, numpy packing,
# socket calls); the Rust client's CPU (its rusage); the remainder of the wall time is the wait
# for the loopback round trips (one per N_ENVS env steps; negative when the two overlap). The
# last line is the ratio, e.g.
#   protocol overhead vs SyncVectorEnv: 1.08x (goal <= 1.25x)
#
# CP_PPO_BIN      the binary (default target/release/cp-ppo; `cargo build --release`)
# CP_PPO_PY_VENV  a venv with gymnasium and numpy (default /var/tmp/cp-ppo-venv)
# SECONDS_EACH    seconds per measurement (default 5);  ROUNDS  rounds of each (default 3)
# Take numbers on a quiet machine: the server and the client share its cores.
set -euo pipefail
cd "$(dirname "$0")/.."
env_id="${1:-CartPole-v1}"
n_envs="${2:-8}"
seconds="${SECONDS_EACH:-5}"
rounds="${ROUNDS:-3}"
bin="${CP_PPO_BIN:-target/release/cp-ppo}"
venv="${CP_PPO_PY_VENV:-/var/tmp/cp-ppo-venv}"
python="$venv/bin/python"
[ -x "$bin" ] || { echo "$bin is missing: cargo build --release" >&2; exit 1; }
[ -x "$python" ] || { echo "$python is missing: set CP_PPO_PY_VENV to a venv with gymnasium" >&2; exit 1; }

dir="$(mktemp -d)"
# The server's stdout in a file: its first line is the address.
(cd clients/python && exec "$python" -m cp_ppo_client.env_server --env "$env_id" --port 0) \
    > "$dir/server.out" 2> "$dir/server.err" &
server=$!
trap 'kill "$server" 2> /dev/null; wait "$server" 2> /dev/null; rm -rf "$dir"' EXIT
for _ in $(seq 600); do
    grep -q "^env_server: serving" "$dir/server.out" 2> /dev/null && break
    kill -0 "$server" 2> /dev/null || { cat "$dir/server.err" >&2; exit 1; }
    sleep 0.1
done
address="$(sed -n 's/^env_server: serving .* on //p' "$dir/server.out")"
[ -n "$address" ] || { echo "the env server printed no address" >&2; cat "$dir/server.err" >&2; exit 1; }

"$python" - "$bin" "$address" "$server" "$env_id" "$n_envs" "$seconds" "$rounds" <<'PY'
import json
import os
import statistics
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np

bin_, address, server_pid, env_id, n_envs, seconds, rounds = sys.argv[1:]
server_pid, n_envs, seconds, rounds = int(server_pid), int(n_envs), float(seconds), int(rounds)
tick = os.sysconf("SC_CLK_TCK")


def server_cpu():
    """The env server's user + system CPU seconds so far (all its threads)."""
    with open(f"/proc/{server_pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / tick


def run(command):
    """(the JSON line it printed, its wall seconds, its user + system CPU seconds)."""
    started = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
    out = process.stdout.read()
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode:
        raise SystemExit(f"{command[0]} failed ({process.returncode})")
    return json.loads(out.strip().splitlines()[-1]), time.perf_counter() - started, usage.ru_utime + usage.ru_stime


def bare_step_seconds(duration=1.5, seed=0):
    """CPU seconds per env step of n_envs bare envs (no wrappers) stepped in one Python loop
    (CPU time, not wall time: the machine may be busy)."""
    envs = [gym.make(env_id).unwrapped for _ in range(n_envs)]
    space = envs[0].action_space
    space.seed(seed)
    actions = [space.sample() for _ in range(4096)]
    for i, env in enumerate(envs):
        env.reset(seed=seed + i)
    steps = 0
    started = time.process_time()
    while time.process_time() - started < duration:
        for a in range(0, len(actions), n_envs):
            for env, action in zip(envs, actions[a : a + n_envs]):
                _, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    env.reset()
            steps += n_envs
    elapsed = time.process_time() - started
    for env in envs:
        env.close()
    return elapsed / steps


protocol, sync, shares, bare = [], [], [], []
print(f"{env_id}, {n_envs} envs, {rounds} rounds of {seconds:g} s each, alternating; env server at {address}")
for r in range(1, rounds + 1):
    before = server_cpu()
    line, wall, client_cpu = run([bin_, "env", "bench", address, "--num-envs", str(n_envs), "--seconds", str(seconds)])
    server = server_cpu() - before
    rate = line["env_steps_per_second"]
    steps = rate * seconds  # the steps of its timed loop (the connection's setup is not timed)
    protocol.append(rate)
    shares.append({"wall": wall, "server": server / steps, "client": client_cpu / steps, "step": 1 / rate,
                   "server_busy": server / wall})
    line, _, _ = run([sys.executable, "benches/gym_vector_speed.py", "--env", env_id, "--n-envs", str(n_envs),
                      "--seconds", str(seconds)])
    sync.append(line["env_steps_per_second"])
    bare.append(bare_step_seconds(seed=r))
    print(f"round {r}: protocol {protocol[-1]:,.0f} env steps/s (env server CPU busy "
          f"{shares[-1]['server_busy']:.0%} of the wall time), SyncVectorEnv {sync[-1]:,.0f} env steps/s")

bare = statistics.median(bare)
mp, ms = statistics.median(protocol), statistics.median(sync)
print(f"median protocol:      {mp:,.0f} env steps/s (range {min(protocol):,.0f} .. {max(protocol):,.0f})")
print(f"median SyncVectorEnv: {ms:,.0f} env steps/s (range {min(sync):,.0f} .. {max(sync):,.0f})")
us = lambda key: 1e6 * statistics.median(s[key] for s in shares)  # noqa: E731
step, server, client = us("step"), us("server"), us("client")
print(f"per protocol env step (medians): wall {step:.2f} us = env server CPU {server:.2f} us "
      f"(stepping the bare envs, CPU time, {1e6 * bare:.2f} us, the rest {server - 1e6 * bare:.2f} us: frame handling, "
      f"numpy packing, socket calls) + cp-ppo client CPU {client:.2f} us + waiting for the round trip "
      f"{step - server - client:.2f} us (one round trip per {n_envs} env steps: "
      f"{n_envs * step:.1f} us each)")
print(f"in-process SyncVectorEnv: {1e6 / ms:.2f} us per env step (its wrappers and autoreset included)")
print(f"protocol overhead vs SyncVectorEnv: {ms / mp:.2f}x (goal <= 1.25x)")
PY
