#!/usr/bin/env python3
"""Checks the certified /predict interval against the real Gymnasium, as a user would.

For each (env, algorithm): trains a job on a running `cp-ppo serve` (it certifies its final
checkpoint before it succeeds), then plays EPISODES episodes of the real Gymnasium env with
actions sampled from the `distribution` that /predict returns (Gaussian samples clipped to the
action bounds), draws one state per episode uniformly among its steps inside the time limit,
continues the episode past the limit until it terminates or gamma^k < 1e-4, and asks whether
the state's discounted return-to-go lies in the interval /predict gave for it.

Passes when every coverage is within three binomial standard errors of 1 - alpha. Seeds and
alphas are drawn at random unless given, and printed, so a run can be repeated.

    scripts/check_gymnasium_coverage.py --server http://127.0.0.1:8080 [--json]

Remote envs (docs/ENV_PROTOCOL.md): with --remote-envs ID[,ID...] the script starts one env
server per ID (`python -m cp_ppo_client.env_server --env ID --port 0`, run with this script's
Python from clients/python), registers it with POST /envs as `remote-<ID>`, trains the same
jobs on it and checks them against `gymnasium.make(ID, **options)` made here, the time limit
being the registration's max_episode_steps. A Discrete observation is posted one-hot, as the
agent sees it. --env-option ID:KEY=VALUE (repeatable) passes KEY=VALUE to that ID's server and
to gymnasium.make here (VALUE parsed as JSON when it parses, else a string, as the server
does). The servers stop when the script exits. Built-in envs run only with --envs then:

    scripts/check_gymnasium_coverage.py --remote-envs FrozenLake-v1,InvertedPendulum-v5 \\
        --env-option FrozenLake-v1:is_slippery=false

Needs gymnasium and numpy (pip install gymnasium numpy); talks HTTP with the standard library;
remote envs need the env server's Python to have what the env needs (mujoco for MuJoCo envs).
"""

import argparse
import atexit
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

import gymnasium as gym
import numpy as np

RETURN_TOLERANCE = 1e-4
# The certification's floor of sigma(s) in its score (agent::conformal::floored_sigma).
SIGMA_FLOOR = 1e-6
# States per POST /predict (the service's limit).
MAX_PREDICT_STATES = 1024
# A remote check also reports the coverage counting a return within this fraction of the
# interval's width of an endpoint as covered (a tie): where the returns have atoms
# (FrozenLake's G = 0) and the conformal quantile sits on one, float32 rounding (V(s) differs in
# its last bits with /predict's batch size) moves the endpoint across the whole atom.
ENDPOINT_TOLERANCE = 1e-6
DEFAULT_ENVS = "CartPole-v1,Acrobot-v1,Pendulum-v1"
CLIENTS_DIR = Path(__file__).resolve().parents[1] / "clients" / "python"
# How long an env server may take to print its "serving" line (importing MuJoCo takes seconds).
ENV_SERVER_START_SECONDS = 120


def call_status(server, method, path, body=None, token=None):
    """(HTTP status, decoded JSON body or None); HTTP errors are returned, not raised."""
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(server + path, data=data, method=method)
    request.add_header("Content-Type", "application/json")
    if token:
        request.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(request, timeout=120) as response:
            raw = response.read()
            return response.status, (json.loads(raw) if raw else None)
    except urllib.error.HTTPError as e:
        raw = e.read().decode()
        try:
            return e.code, json.loads(raw)
        except ValueError:
            return e.code, raw


def call(server, method, path, body=None, token=None):
    status, answer = call_status(server, method, path, body, token)
    if status >= 400:
        text = answer if isinstance(answer, str) else json.dumps(answer)
        raise SystemExit(f"{method} {path}: {status} {text}")
    return answer


def submit(args, body):
    """POST /jobs: the queued job."""
    return call(args.server, "POST", "/jobs", body, args.token)


def wait(args, job, poll=1.0):
    """The job once it ended; exits unless it succeeded with a certification."""
    while job["status"] in ("queued", "running"):
        time.sleep(poll)
        job = call(args.server, "GET", f"/jobs/{job['id']}", token=args.token)
    if job["status"] != "succeeded" or not job.get("certification"):
        raise SystemExit(f"job {job['id']} ended {job['status']}: {job.get('error')}")
    return job


def train(args, env_id, algorithm, seed, overrides=None):
    """Trains one job (the preset, the seed, --total-steps and any `overrides` config fields)
    and waits for it."""
    body = {"env": env_id, "algorithm": algorithm, "seed": seed}
    if getattr(args, "total_steps", None):
        body["total_steps"] = args.total_steps
    body.update(overrides or {})
    return wait(args, submit(args, body))


def horizon(gamma):
    return int(math.floor(math.log(RETURN_TOLERANCE) / math.log(gamma))) + 1


def sample(distribution, space, rng):
    if "probabilities" in distribution:
        p = np.asarray(distribution["probabilities"], dtype=np.float64)
        return int(rng.choice(len(p), p=p / p.sum()))
    mean = np.asarray(distribution["mean"], dtype=np.float64)
    std = np.asarray(distribution["std"], dtype=np.float64)
    action = mean + std * rng.standard_normal(mean.shape)
    return np.clip(action, space.low, space.high).astype(np.float32)


def observation_encoder(space):
    """The observation as the agent sees it, a list to post to /predict: a Box flattened (C
    order), a Discrete one-hot of length n (index minus the space's start)."""
    if isinstance(space, gym.spaces.Box):
        return lambda obs: np.asarray(obs).ravel().tolist()
    if isinstance(space, gym.spaces.Discrete):
        n, start = int(space.n), int(space.start)

        def one_hot(obs):
            row = [0.0] * n
            row[int(obs) - start] = 1.0
            return row

        return one_hot
    raise SystemExit(f"observation space {space} is not supported (Box or Discrete only)")


def check(
    args, job, alpha, check_seed, gym_id=None, options=None, max_episode_steps=None, scores=False
):
    """Plays args.episodes episodes of gymnasium.make(gym_id or the job's env, **options) and
    measures the coverage of the job's certified interval at alpha; the time limit is
    max_episode_steps, else the env's spec's. With `scores`, the result also lists every drawn
    state's conformal score |G - V| / max(sigma, 1e-6), as the certification scores its own."""
    env_id, gamma = gym_id or job["env"], job["config"]["gamma"]
    k = horizon(gamma)
    rng = np.random.default_rng(check_seed)
    envs = [gym.make(env_id, **(options or {})) for _ in range(args.episodes)]
    encode = observation_encoder(envs[0].observation_space)
    obs = [env.reset(seed=int(rng.integers(2**31)))[0] for env in envs]
    limit = max_episode_steps or envs[0].spec.max_episode_steps
    rewards = [[] for _ in envs]
    intervals = [[] for _ in envs]
    in_limit = [True] * len(envs)  # still playing the episode as training sees it
    drawn = [None] * len(envs)
    active = list(range(len(envs)))
    calibration = None
    while active:
        predictions = []
        for at in range(0, len(active), MAX_PREDICT_STATES):
            answer = call(
                args.server,
                "POST",
                "/predict",
                {
                    "job_id": job["id"],
                    "states": [encode(obs[i]) for i in active[at : at + MAX_PREDICT_STATES]],
                    "alpha": alpha,
                },
                args.token,
            )
            calibration = answer["calibration"]
            predictions += answer["predictions"]
        still = []
        for i, prediction in zip(active, predictions):
            if in_limit[i]:
                intervals[i].append(
                    (prediction["lower"], prediction["upper"], prediction["value"], prediction["sigma"])
                )
            action = sample(prediction["distribution"], envs[i].action_space, rng)
            obs[i], reward, terminated, _, _ = envs[i].step(action)
            rewards[i].append(float(reward))
            if in_limit[i] and (terminated or len(rewards[i]) >= limit):
                in_limit[i] = False
                drawn[i] = int(rng.integers(len(rewards[i])))
            # The time limit cut the episode, not the task: the return goes on past it.
            if not terminated and (in_limit[i] or len(rewards[i]) < drawn[i] + k):
                still.append(i)
        active = still
    for env in envs:
        env.close()
    covered = 0
    covered_loose = 0  # ties (within ENDPOINT_TOLERANCE widths of an endpoint) counted in
    widths = []
    drawn_scores = []
    for i in range(len(envs)):
        t = drawn[i]
        g = 0.0
        for r in reversed(rewards[i][t : t + k]):
            g = r + gamma * g
        lower, upper, value, sigma = intervals[i][t]
        # A run without an uncertainty head serves no sigma: its score is |G - V| (sigma = 1).
        sigma = 1.0 if sigma is None else sigma
        drawn_scores.append(abs(g - value) / max(sigma, SIGMA_FLOOR))
        if lower is not None and lower <= g <= upper:
            covered += 1
        if lower is not None:
            slack = ENDPOINT_TOLERANCE * (upper - lower)
            covered_loose += lower - slack <= g <= upper + slack
        if lower is not None:
            widths.append(upper - lower)
    n = len(envs)
    coverage = covered / n
    se = math.sqrt(alpha * (1 - alpha) / n)
    result = {
        "job": job["id"],
        "env": env_id,
        "algorithm": job["algorithm"],
        "train_seed": job["config"]["seed"],
        "check_seed": check_seed,
        "alpha": alpha,
        "kind": calibration["kind"],
        "q_hat": calibration["q_hat"],
        "episodes": n,
        "coverage": coverage,
        "target": 1 - alpha,
        "se": se,
        "z": (coverage - (1 - alpha)) / se,
        "median_width": float(np.median(widths)) if widths else None,
        "certified_test_coverage": calibration["test_coverage"],
        "passed": calibration["kind"] == "certified" and abs(coverage - (1 - alpha)) <= 3 * se,
    }
    if scores:
        result["scores"] = drawn_scores
    if gym_id is not None:
        result.update(
            covered=covered,
            coverage_loose=covered_loose / n,
            served_as=job["env"],
            options=options or {},
            limit=limit,
        )
    return result


# ---- remote envs: env servers started here ----


def parse_value(text):
    """An option's value as the env server parses it: JSON when it parses, else the string."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def parse_env_option(text):
    """Parses "ID:KEY=VALUE" into (ID, "KEY=VALUE"); the ID may hold colons, KEY may not."""
    left, sep, value = text.partition("=")
    env_id, colon, key = left.rpartition(":")
    if not sep or not colon or not env_id or not key:
        raise argparse.ArgumentTypeError(f"not ID:KEY=VALUE: {text!r}")
    return env_id, f"{key}={value}"


def options_of(option_texts):
    """["KEY=VALUE", ...] -> {KEY: parsed VALUE}, as gymnasium.make's keyword arguments."""
    return {key: parse_value(value) for key, _, value in (t.partition("=") for t in option_texts)}


def _parent_death_signal():
    """A function for the child before exec that asks Linux for a SIGTERM when this script
    dies, even by SIGKILL (prctl PR_SET_PDEATHSIG); None elsewhere. Looked up here, so that
    the child only calls it."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    return lambda: prctl(1, int(signal.SIGTERM))


class EnvServer:
    """`python -m cp_ppo_client.env_server --env ID --port 0 [--env-option K=V ...]` in a
    subprocess; `address` is the HOST:PORT it printed. stop() (also at exit) ends it. Its
    output goes to a temporary file (no pipe to drain, no thread), removed at stop()."""

    def __init__(self, env_id, option_texts=(), python=sys.executable, extra_args=()):
        self.env_id = env_id
        self.option_texts = list(option_texts)
        self.options = options_of(self.option_texts)
        command = [python, "-m", "cp_ppo_client.env_server", "--env", env_id, "--port", "0"]
        for text in self.option_texts:
            command += ["--env-option", text]
        command += list(extra_args)
        environment = dict(os.environ)
        environment["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(CLIENTS_DIR), environment.get("PYTHONPATH")) if p
        )
        environment["PYTHONUNBUFFERED"] = "1"
        self.log = tempfile.NamedTemporaryFile(  # noqa: SIM115 - kept until stop()
            prefix=f"env_server-{re.sub(r'[^A-Za-z0-9._-]', '_', env_id)}-", suffix=".log"
        )
        self.process = subprocess.Popen(
            command,
            cwd=CLIENTS_DIR,
            env=environment,
            stdin=subprocess.DEVNULL,
            stdout=self.log,
            stderr=subprocess.STDOUT,
            # This script starts no threads, so the child may run Python before its exec.
            preexec_fn=_parent_death_signal(),  # noqa: PLW1509
        )
        atexit.register(self.stop)
        deadline = time.monotonic() + ENV_SERVER_START_SECONDS
        while True:
            for line in self._output().splitlines():
                if line.startswith("env_server: serving ") and " on " in line:
                    self.address = line.rsplit(" on ", 1)[1].strip()
                    return
            code = self.process.poll()
            if code is not None:
                raise SystemExit(
                    f"the env server for {env_id} exited ({code}) before serving{self._tail()}"
                )
            if time.monotonic() > deadline:
                self.stop()
                raise SystemExit(
                    f"the env server for {env_id} printed no address in "
                    f"{ENV_SERVER_START_SECONDS} s{self._tail()}"
                )
            time.sleep(0.05)

    def _output(self):
        try:
            return Path(self.log.name).read_text(errors="replace")
        except OSError:
            return ""

    def _tail(self, chars=2000):
        text = self._output()
        return f":\n{text[-chars:]}" if text.strip() else ""

    @property
    def port(self):
        return int(self.address.rsplit(":", 1)[1])

    def stop(self, wait_seconds=10.0):
        if self.process.poll() is None:
            self.process.terminate()  # SIGTERM: the server closes its envs and exits
            try:
                self.process.wait(wait_seconds)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if not self.log.closed:
            self.log.close()


def remote_name(env_id, suffix=""):
    """`remote-<ID>` (plus suffix) as a registered name: 1 to 64 of letters, digits, -_."""
    base = "remote-" + re.sub(r"[^A-Za-z0-9._-]", "_", env_id)
    return base[: 64 - len(suffix)] + suffix


def register_remote(args, env_id, address, max_episode_steps=None, timeout_seconds=None):
    """POST /envs as remote-<ID>; a previous registration of that name is deleted when no job
    names it, else this one gets the name remote-<ID>-<PORT>. Returns the EnvInfo."""
    body = {"name": remote_name(env_id), "address": address}
    if max_episode_steps:
        body["max_episode_steps"] = max_episode_steps
    if timeout_seconds:
        body["timeout_seconds"] = timeout_seconds
    status, answer = call_status(args.server, "POST", "/envs", body, args.token)
    if status == 409:
        freed, _ = call_status(args.server, "DELETE", f"/envs/{body['name']}", token=args.token)
        if freed != 204:
            body["name"] = remote_name(env_id, "-" + address.rsplit(":", 1)[1])
        status, answer = call_status(args.server, "POST", "/envs", body, args.token)
    if status != 201:
        text = answer if isinstance(answer, str) else json.dumps(answer)
        raise SystemExit(f"POST /envs {body['name']} ({address}): {status} {text}")
    return answer


class RemoteEnv:
    """A started env server and its registration: what a job names and what check() makes."""

    def __init__(self, args, env_id, option_texts=(), python=sys.executable, **registration):
        self.env_id = env_id
        self.server = EnvServer(env_id, option_texts, python)
        self.options = self.server.options
        self.info = register_remote(args, env_id, self.server.address, **registration)
        self.name = self.info["id"]
        self.max_episode_steps = self.info["max_episode_steps"]

    def check(self, args, job, alpha, check_seed):
        return check(
            args, job, alpha, check_seed, self.env_id, self.options, self.max_episode_steps
        )

    def stop(self):
        self.server.stop()


def _exit_on_sigterm():
    """SIGTERM ends the script through SystemExit, so that atexit stops the env servers."""

    def handler(signum, _frame):
        signal.signal(signum, signal.SIG_DFL)
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, handler)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--server", default="http://127.0.0.1:8080")
    parser.add_argument("--token", default=os.environ.get("CP_PPO_API_TOKEN"))
    parser.add_argument(
        "--envs", help=f"built-in envs (default {DEFAULT_ENVS}; none with --remote-envs)"
    )
    parser.add_argument(
        "--remote-envs",
        default="",
        metavar="ID[,ID...]",
        help="Gymnasium ids to serve with the env server, register and check",
    )
    parser.add_argument(
        "--env-option",
        action="append",
        type=parse_env_option,
        default=[],
        metavar="ID:KEY=VALUE",
        help="an option of a remote env, for its server and for gymnasium.make (repeatable)",
    )
    parser.add_argument(
        "--env-server-python",
        default=sys.executable,
        help="the Python that runs the env servers (default: this one)",
    )
    parser.add_argument("--algorithms", default="ppo,cp-ppo")
    parser.add_argument("--episodes", type=int, default=400)
    parser.add_argument("--seed", type=int, help="seed of everything drawn here (default: random)")
    parser.add_argument("--alpha", type=float, help="one alpha for every job (default: random)")
    parser.add_argument("--total-steps", type=int, help="override the presets' training length")
    parser.add_argument("--json", action="store_true", help="one JSON line per check")
    args = parser.parse_args()
    remote_ids = [e for e in args.remote_envs.split(",") if e]
    if args.envs is None:
        args.envs = "" if remote_ids else DEFAULT_ENVS
    for env_id, _ in args.env_option:
        if env_id not in remote_ids:
            parser.error(f"--env-option for {env_id}, which --remote-envs does not name")
    seed = args.seed if args.seed is not None else int.from_bytes(os.urandom(4), "little")
    rng = np.random.default_rng(seed)
    print(f"check seed {seed}", file=sys.stderr)
    _exit_on_sigterm()
    remotes = {}
    for env_id in remote_ids:
        texts = [text for e, text in args.env_option if e == env_id]
        remote = RemoteEnv(args, env_id, texts, args.env_server_python)
        remotes[remote.name] = remote
        print(
            f"serving {env_id}{' ' + json.dumps(remote.options) if remote.options else ''} "
            f"at {remote.server.address} as {remote.name}",
            file=sys.stderr,
        )
    env_names = [e for e in args.envs.split(",") if e] + list(remotes)
    pairs = [(e, a) for e in env_names for a in args.algorithms.split(",")]
    jobs = [(env_id, algo, int(rng.integers(1000, 2**31))) for env_id, algo in pairs]
    failed = 0
    for env_id, algorithm, train_seed in jobs:
        alpha = args.alpha if args.alpha is not None else float(np.round(rng.uniform(0.05, 0.3), 3))
        job = train(args, env_id, algorithm, train_seed)
        check_seed = int(rng.integers(2**31))
        if env_id in remotes:
            result = remotes[env_id].check(args, job, alpha, check_seed)
        else:
            result = check(args, job, alpha, check_seed)
        failed += not result["passed"]
        if args.json:
            print(json.dumps(result))
        else:
            print(
                f"{env_id} {algorithm} (train seed {train_seed}, alpha {alpha}): coverage "
                f"{result['coverage']:.3f} over {result['episodes']} episodes, target "
                f"{result['target']:.3f} +- 3 x {result['se']:.3f} (z = {result['z']:+.2f}), "
                f"{result['kind']} q-hat {result['q_hat']}, median width "
                f"{result['median_width']}: {'ok' if result['passed'] else 'FAILED'}"
            )
    for remote in remotes.values():
        remote.stop()
    print(f"{len(jobs) - failed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
