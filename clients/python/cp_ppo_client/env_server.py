"""The env server: serves a Gymnasium env to cp-ppo over the env-server protocol, version 1
(docs/ENV_PROTOCOL.md).

    python -m cp_ppo_client.env_server --env CartPole-v1 --port 7000
    python -m cp_ppo_client.env_server --make mypackage.envs:make_env --env-option size=8 --port 7000

Every connection gets its own vector of envs (HELLO's num_envs), stepped in the connection's
thread or, with --processes, in worker processes. The env is served without Gymnasium's
TimeLimit (and without the order-enforcing and env-checker wrappers, which only check): SPEC
reports the limit, and the service applies it itself.

Hand-written (not generated from openapi/openapi.json): clients/generate.sh keeps it when it
regenerates the package. Needs numpy and gymnasium (the `env-server` extra).
"""

from __future__ import annotations

import argparse
import functools
import importlib
import json
import math
import multiprocessing
import os
import signal
import socket
import struct
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field, replace
from typing import Any

import gymnasium
import numpy as np

from cp_ppo_client import env_protocol as P

FAULTS = ("nan_obs", "inf_reward", "wrong_shape", "oversize", "bad_version", "stall", "die")
# The faults that strike at a connection's first STEP (bad_version strikes at every SPEC).
STEP_FAULTS = frozenset(FAULTS) - {"bad_version"}
# The wrappers gymnasium.make adds that the server drops: TimeLimit (the service applies the
# limit itself) and two that only check the env's use, which the protocol checks already.
STRIPPED_WRAPPERS = (
    gymnasium.wrappers.TimeLimit,
    gymnasium.wrappers.OrderEnforcing,
    gymnasium.wrappers.PassiveEnvChecker,
)
OVERSIZE_LENGTH = 1 << 30
_HEADER = struct.Struct("<IB")


class EnvError(Exception):
    """An env's reset or step raised (ERROR env_error)."""


class MakeFailed(Exception):
    """A worker process could not make its envs (ERROR make_failed); the text says why."""


def _exception_text(e: BaseException) -> str:
    text = str(e)
    return f"{type(e).__name__}: {text}" if text else type(e).__name__


def parse_option(text: str) -> tuple[str, Any]:
    """Parses "key=value": the value as JSON when it parses (false, 9.81, [1, 2], "x"), else the
    string itself (rgb_array, 4x4)."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"not key=value: {text!r}")
    try:
        return key, json.loads(value)
    except ValueError:
        return key, value


@dataclass(frozen=True)
class EnvFactory:
    """How to make one env: `gymnasium.make(env_id, **options)` or `function(**options)` for
    make = "module:function". Picklable, so worker processes make their own."""

    env_id: str | None = None
    make: str | None = None
    options: dict[str, Any] = field(default_factory=dict)
    # SPEC's env version, when known already (looking it up takes a while).
    version: str | None = None

    def _function(self) -> Any:
        assert self.make is not None
        module_name, sep, attribute = self.make.partition(":")
        if not sep or not module_name or not attribute:
            raise ValueError(f"--make wants module:function, got {self.make!r}")
        target: Any = importlib.import_module(module_name)
        for part in attribute.split("."):
            target = getattr(target, part)
        return target

    def make_raw(self) -> gymnasium.Env:
        if self.env_id is not None:
            env = gymnasium.make(self.env_id, disable_env_checker=True, **self.options)
        else:
            env = self._function()(**self.options)
        if not isinstance(env, gymnasium.Env):
            raise TypeError(f"{self.make} returned a {type(env).__name__}, not a gymnasium.Env")
        return env

    def env_version(self) -> str:
        return self.version or _env_version(self.make)


@functools.cache
def _env_version(make: str | None) -> str:
    """SPEC's env version: gymnasium's, after that of the distribution of --make's module."""
    version = f"gymnasium {gymnasium.__version__}"
    if make is None:
        return version
    top = make.partition(":")[0].split(".")[0]
    try:
        from importlib import metadata

        for dist in metadata.packages_distributions().get(top, []):
            return f"{dist} {metadata.version(dist)}, {version}"
    except Exception:  # noqa: BLE001, S110 - the version is free text: fall back to gymnasium's
        pass
    return version


def strip_wrappers(env: gymnasium.Env) -> tuple[gymnasium.Env, int | None]:
    """The env without STRIPPED_WRAPPERS anywhere in its wrapper chain, and the outermost
    TimeLimit's max_episode_steps (None without one)."""
    limit: int | None = None

    def note(wrapper: Any) -> None:
        nonlocal limit
        if limit is None and isinstance(wrapper, gymnasium.wrappers.TimeLimit):
            limit = int(wrapper._max_episode_steps)

    while isinstance(env, STRIPPED_WRAPPERS):
        note(env)
        env = env.env
    outer = env
    while isinstance(outer, gymnasium.Wrapper):
        inner = outer.env
        if isinstance(inner, STRIPPED_WRAPPERS):
            note(inner)
            outer.env = inner.env
        else:
            outer = inner
    return env, limit


def make_env(factory: EnvFactory) -> tuple[gymnasium.Env, int]:
    """A served env (wrappers stripped) and its max_episode_steps (0: none)."""
    env = factory.make_raw()
    spec_limit = env.spec.max_episode_steps if env.spec is not None else None
    env, limit = strip_wrappers(env)
    if limit is None:
        limit = spec_limit
    return env, int(limit or 0)


@dataclass
class Layout:
    """What a connection needs of its env's spaces: the wire spaces, the observation's shape
    and size, the action's decoding."""

    env_name: str
    env_version: str
    max_episode_steps: int
    observation: P.Space
    action: P.Space
    obs_shape: tuple[int, ...] = ()
    obs_size: int = 1
    obs_start: int = 0
    act_start: int = 0
    act_shape: tuple[int, ...] = ()
    act_dtype: Any = None

    @property
    def supported(self) -> bool:
        return not isinstance(self.observation, P.UnsupportedSpace) and not isinstance(
            self.action, P.UnsupportedSpace
        )

    def unsupported_message(self) -> str:
        parts = []
        if isinstance(self.observation, P.UnsupportedSpace):
            parts.append(f"the observation space {self.observation.description}")
        if isinstance(self.action, P.UnsupportedSpace):
            parts.append(f"the action space {self.action.description}")
        return (
            " and ".join(parts) + " is not supported (only Box and Discrete spaces are):"
            " this connection serves its SPEC only"
        )


def layout_of(env: gymnasium.Env, factory: EnvFactory, max_episode_steps: int) -> Layout:
    observation, obs_start = P.space_from_gymnasium(env.observation_space)
    action, act_start = P.space_from_gymnasium(env.action_space)
    if factory.env_id is not None:
        name = factory.env_id
    else:
        spec = env.spec
        name = spec.id if spec is not None and spec.id else str(factory.make)
    layout = Layout(name, factory.env_version(), max_episode_steps, observation, action)
    if isinstance(observation, P.BoxSpace):
        layout.obs_shape = tuple(observation.shape)
        layout.obs_size = observation.size
    layout.obs_start = obs_start
    layout.act_start = act_start
    if isinstance(action, P.BoxSpace):
        layout.act_shape = tuple(action.shape)
        layout.act_dtype = np.dtype(env.action_space.dtype)
    return layout


def spec_of(layout: Layout, frame_limit: int, version: int = P.PROTOCOL_VERSION) -> P.Spec:
    return P.Spec(
        version=version,
        env_name=layout.env_name,
        env_version=layout.env_version,
        max_episode_steps=layout.max_episode_steps,
        observation_space=layout.observation,
        action_space=layout.action,
        frame_limit=frame_limit,
    )


class EnvSet:
    """A vector of envs stepped in the calling thread. It writes observations into the arrays
    it is given (views of the reply frame), so both modes share this code and give the same
    results: the worker processes of --processes each run one."""

    def __init__(self, envs: list[gymnasium.Env], layout: Layout):
        self.envs = envs
        self.n = len(envs)
        self.box = isinstance(layout.observation, P.BoxSpace)
        self.shape = layout.obs_shape
        self.start = layout.obs_start
        self._obs: list[Any] = [None] * self.n

    def _store(self, out: np.ndarray, rows: list[Any], which: Any) -> None:
        """out[:len(rows)] = rows, cast to float32 (Discrete: minus the space's start). The
        first row's shape is checked; numpy refuses rows of unequal shapes."""
        m = len(rows)
        if self.box:
            first = np.asarray(rows[0])
            if first.shape != self.shape:
                self._wrong_shape(rows, which)
        try:
            out[:m] = rows
        except (ValueError, TypeError):
            self._wrong_shape(rows, which)
            raise
        if self.start:
            out[:m] -= self.start

    def _wrong_shape(self, rows: list[Any], which: Any) -> None:
        for row, index in zip(rows, which):
            shape = np.shape(row)
            if shape != self.shape:
                raise ValueError(
                    f"env {index} returned an observation of shape {shape}, its space has"
                    f" shape {self.shape}"
                )

    def reset(self, entries: list[P.ResetEntry], out: np.ndarray) -> None:
        """Resets the envs in entries' order, observation j into out[j]."""
        envs = self.envs
        try:
            rows = []
            for index, seed in entries:
                if seed is None:
                    obs, _ = envs[index].reset()
                else:
                    obs, _ = envs[index].reset(seed=seed)
                rows.append(obs)
            self._store(out, rows, [index for index, _ in entries])
        except Exception as e:
            raise EnvError(_exception_text(e)) from e

    def step(
        self,
        actions: Any,
        modes: Any,
        obs_out: np.ndarray,
        final_out: np.ndarray,
        rewards: list[float],
        flags: list[int],
    ) -> int:
        """Steps every env with actions[i] and autoreset modes[i]: observations into obs_out,
        rewards and flags into the lists, the final observations of the envs it reset into
        final_out[0..k] in env order. Returns k."""
        envs = self.envs
        rows = self._obs
        finals = []
        reset = []
        try:
            for i in range(self.n):
                env = envs[i]
                obs, reward, terminated, truncated, _ = env.step(actions[i])
                f = 1 if terminated else 0
                if truncated:
                    f |= 2
                mode = modes[i]
                if mode == 2 or (f and mode == 1):
                    finals.append(obs)
                    reset.append(i)
                    obs, _ = env.reset()
                    f |= 4
                rows[i] = obs
                rewards[i] = float(reward)
                flags[i] = f
            self._store(obs_out, rows, range(self.n))
            if finals:
                self._store(final_out, finals, reset)
        except Exception as e:
            raise EnvError(_exception_text(e)) from e
        return len(finals)

    def close(self) -> None:
        for env in self.envs:
            try:
                env.close()
            except Exception:  # noqa: BLE001, S110 - closing is best effort
                pass
        self.envs = []


def make_envs(factory: EnvFactory, count: int) -> tuple[list[gymnasium.Env], Layout]:
    """count >= 1 envs and the first one's layout; closes what it made when one fails."""
    envs: list[gymnasium.Env] = []
    try:
        env, limit = make_env(factory)
        envs.append(env)
        layout = layout_of(env, factory, limit)
        for _ in range(count - 1):
            envs.append(make_env(factory)[0])
    except BaseException:
        for env in envs:
            try:
                env.close()
            except Exception:  # noqa: BLE001, S110
                pass
        raise
    return envs, layout


# ---- --processes: the envs in worker processes ----


def _worker_main(conn: Any, factory: EnvFactory, count: int) -> None:
    """A worker process: makes `count` envs, then answers ("reset", entries) and ("step",
    actions, modes) with ("ok", ...) or ("error", text) until ("close",) or EOF."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        envs, layout = make_envs(factory, count)
    except Exception as e:  # noqa: BLE001
        conn.send(("error", _exception_text(e)))
        return
    envset = EnvSet(envs, layout)
    conn.send(("ok", layout))
    shape = (count,) + layout.obs_shape
    obs_out = np.zeros(shape, dtype=np.float32)
    final_out = np.zeros(shape, dtype=np.float32)
    rewards = [0.0] * count
    flags = [0] * count
    try:
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                break
            command = message[0]
            try:
                if command == "step":
                    k = envset.step(message[1], message[2], obs_out, final_out, rewards, flags)
                    conn.send(("ok", obs_out.tobytes(), rewards, flags, final_out[:k].tobytes()))
                elif command == "reset":
                    entries = message[1]
                    envset.reset(entries, obs_out)
                    conn.send(("ok", obs_out[: len(entries)].tobytes()))
                else:
                    break
            except EnvError as e:
                conn.send(("error", str(e)))
    finally:
        envset.close()


def _mp_context() -> Any:
    methods = multiprocessing.get_all_start_methods()
    if "forkserver" in methods:
        context = multiprocessing.get_context("forkserver")
        # Not this module: a worker runs the main module (this one under -m) as __mp_main__
        # first, which warns about a module imported already.
        context.set_forkserver_preload(["numpy", "gymnasium"])
        return context
    return multiprocessing.get_context("spawn")


_MP_CONTEXT: Any = None
_MP_LOCK = threading.Lock()


class ProcessEnvSet:
    """EnvSet's interface over worker processes, each with a contiguous share of the envs."""

    def __init__(self, factory: EnvFactory, num_envs: int, processes: int):
        global _MP_CONTEXT
        with _MP_LOCK:
            if _MP_CONTEXT is None:
                _MP_CONTEXT = _mp_context()
            context = _MP_CONTEXT
        # The worker's code under its importable name, also when this module runs as __main__.
        target = importlib.import_module("cp_ppo_client.env_server")._worker_main
        count = max(1, min(processes, num_envs))
        bounds = [num_envs * w // count for w in range(count + 1)]
        self.n = num_envs
        self.shares = [(bounds[w], bounds[w + 1]) for w in range(count)]
        self.owner = [0] * num_envs
        for w, (lo, hi) in enumerate(self.shares):
            for i in range(lo, hi):
                self.owner[i] = w
        self.conns: list[Any] = []
        self.procs: list[Any] = []
        try:
            for lo, hi in self.shares:
                parent, child = context.Pipe()
                proc = context.Process(target=target, args=(child, factory, hi - lo), daemon=True)
                proc.start()
                child.close()
                self.conns.append(parent)
                self.procs.append(proc)
            replies = [self._receive(w) for w in range(count)]
        except BaseException:
            self.close()
            raise
        errors = [reply[1] for reply in replies if reply[0] != "ok"]
        if errors:
            self.close()
            raise MakeFailed(errors[0])
        self.layout: Layout = replies[0][1]

    def _receive(self, w: int) -> Any:
        try:
            return self.conns[w].recv()
        except (EOFError, OSError):
            self.procs[w].join(1)
            raise EnvError(
                f"the worker process of envs {self.shares[w][0]}..{self.shares[w][1] - 1} died"
                f" (exit code {self.procs[w].exitcode})"
            ) from None

    def _gather(self, workers: list[int]) -> list[Any]:
        replies = [self._receive(w) for w in workers]
        for reply in replies:
            if reply[0] != "ok":
                raise EnvError(reply[1])
        return replies

    def reset(self, entries: list[P.ResetEntry], out: np.ndarray) -> None:
        per_worker: dict[int, list[tuple[int, P.ResetEntry]]] = {}
        for j, (index, seed) in enumerate(entries):
            w = self.owner[index]
            per_worker.setdefault(w, []).append((j, (index - self.shares[w][0], seed)))
        workers = sorted(per_worker)
        for w in workers:
            self.conns[w].send(("reset", [entry for _, entry in per_worker[w]]))
        shape = out.shape[1:]
        for w, reply in zip(workers, self._gather(workers)):
            rows = np.frombuffer(reply[1], dtype=np.float32)
            rows = rows.reshape((len(per_worker[w]),) + shape)
            for row, (j, _) in zip(rows, per_worker[w]):
                out[j] = row

    def step(
        self,
        actions: Any,
        modes: bytes,
        obs_out: np.ndarray,
        final_out: np.ndarray,
        rewards: list[float],
        flags: list[int],
    ) -> int:
        for w, (lo, hi) in enumerate(self.shares):
            self.conns[w].send(("step", actions[lo:hi], modes[lo:hi]))
        shape = obs_out.shape[1:]
        k = 0
        for (lo, hi), reply in zip(self.shares, self._gather(list(range(len(self.shares))))):
            _, obs, share_rewards, share_flags, finals = reply
            obs_out[lo:hi] = np.frombuffer(obs, dtype=np.float32).reshape((hi - lo,) + shape)
            rewards[lo:hi] = share_rewards
            flags[lo:hi] = share_flags
            resets = sum(1 for f in share_flags if f & 4)
            rows = np.frombuffer(finals, dtype=np.float32).reshape((resets,) + shape)
            final_out[k : k + resets] = rows
            k += resets
        return k

    def close(self) -> None:
        for conn in self.conns:
            try:
                conn.send(("close",))
            except Exception:  # noqa: BLE001, S110
                pass
        for proc in self.procs:
            proc.join(5)
            if proc.is_alive():
                proc.terminate()
                proc.join(1)
        for conn in self.conns:
            conn.close()
        self.conns = []
        self.procs = []


# ---- Connections ----


class _Done(Exception):
    """The conversation ended (CLOSE, or a fault that ends it)."""


@dataclass
class ServerConfig:
    factory: EnvFactory
    max_envs: int = 256
    idle_timeout: float | None = 300.0
    max_frame: int = P.DEFAULT_SERVER_FRAME_LIMIT
    processes: int = 0  # 0: step in the connection's thread
    fault: str | None = None


class Connection:
    def __init__(self, config: ServerConfig, sock: socket.socket, peer: Any):
        self.config = config
        self.sock = sock
        self.peer = peer
        self.envset: EnvSet | ProcessEnvSet | None = None
        self.fault = config.fault if config.fault in STEP_FAULTS else None

    def abort(self) -> None:
        """Wakes the connection's thread (server shutdown): its socket reads EOF."""
        try:
            self.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass

    def run(self) -> None:
        try:
            self._converse()
        except _Done:
            pass
        except P.ProtocolError as e:
            self._send_error(e.code, e.message)
        except EnvError as e:
            self._send_error(P.ENV_ERROR, str(e))
        except OSError:
            pass  # the client vanished or stayed idle beyond --idle-timeout: a clean end
        except Exception as e:  # noqa: BLE001 - a bug of the server fails this connection only
            traceback.print_exc(file=sys.stderr)
            self._send_error(P.ENV_ERROR, f"internal error of the env server: {_exception_text(e)}")
        finally:
            try:
                self.sock.close()
            finally:
                if self.envset is not None:
                    self.envset.close()
                    self.envset = None

    def _send_error(self, code: int, message: str) -> None:
        print(
            f"env_server: {self.peer}: ERROR {P.ERROR_NAMES.get(code, code)}: {message}",
            file=sys.stderr,
            flush=True,
        )
        try:
            self.sock.sendall(P.encode_error(code, message))
        except OSError:
            pass

    def _converse(self) -> None:
        reader = P.FrameReader(self.sock, self.config.max_frame)
        # Before HELLO only PING and CLOSE (which need no envs) are in order.
        while True:
            got = reader.read_frame()
            if got is None:
                return
            kind, payload = got
            if kind == P.HELLO:
                self._hello(payload)
                break
            if kind == P.PING:
                self.sock.sendall(P.encode_pong(P.decode_ping(payload)))
            elif kind == P.CLOSE:
                self._close(payload)
            elif kind in (P.RESET, P.STEP):
                raise P.bad_frame(f"{P.KIND_NAMES[kind]} before HELLO")
            else:
                raise P.bad_frame(f"unknown kind {_kind_name(kind)}")
        while True:
            got = reader.read_frame()
            if got is None:
                return
            kind, payload = got
            if kind == P.STEP:
                self._step(payload)
            elif kind == P.RESET:
                self._reset(payload)
            elif kind == P.PING:
                self.sock.sendall(P.encode_pong(P.decode_ping(payload)))
            elif kind == P.CLOSE:
                self._close(payload)
            elif kind == P.HELLO:
                raise P.bad_frame("a second HELLO on the connection")
            else:
                raise P.bad_frame(f"unknown kind {_kind_name(kind)}")

    def _close(self, payload: memoryview) -> None:
        P.decode_empty(payload, "CLOSE")
        self.sock.sendall(P.encode_closed())
        raise _Done

    def _hello(self, payload: memoryview) -> None:
        config = self.config
        _, num_envs = P.decode_hello(payload)
        if num_envs > config.max_envs:
            raise P.ProtocolError(
                P.UNSUPPORTED,
                f"num_envs {num_envs} is beyond this server's limit of {config.max_envs}"
                " (--max-envs)",
            )
        try:
            if num_envs == 0:
                envs, layout = make_envs(config.factory, 1)
                EnvSet(envs, layout).close()
            elif config.processes:
                self.envset = ProcessEnvSet(config.factory, num_envs, config.processes)
                layout = self.envset.layout
            else:
                envs, layout = make_envs(config.factory, num_envs)
                self.envset = EnvSet(envs, layout)
        except (EnvError, MakeFailed) as e:
            raise P.ProtocolError(P.MAKE_FAILED, f"the env could not be made: {e}") from e
        except Exception as e:
            raise P.ProtocolError(
                P.MAKE_FAILED, f"the env could not be made: {_exception_text(e)}"
            ) from e
        self.layout = layout
        self.num_envs = num_envs
        self.unsupported = None
        if num_envs and not layout.supported:
            self.unsupported = layout.unsupported_message()
            self.envset.close()
            self.envset = None
        elif num_envs:
            step_length = 1 + P.step_payload_bytes(layout.action, num_envs)
            if step_length > config.max_frame:
                raise P.ProtocolError(
                    P.UNSUPPORTED,
                    f"num_envs {num_envs} needs STEP frames of {step_length} bytes, beyond this"
                    f" server's frame limit of {config.max_frame} (--max-frame)",
                )
            self._prepare(num_envs, layout)
        version = 99 if config.fault == "bad_version" else P.PROTOCOL_VERSION
        self.sock.sendall(P.encode_spec(spec_of(layout, config.max_frame, version)))

    def _prepare(self, n: int, layout: Layout) -> None:
        """The reply buffer (a STEPPED with every env reset is the largest reply) and its
        views: observations, final observations, and the packing of rewards and flags."""
        size = layout.obs_size
        obs_bytes = 4 * n * size
        self.obs_bytes = obs_bytes
        self.out = bytearray(P.HEADER_BYTES + 2 * obs_bytes + 9 * n)
        shape = (n,) + layout.obs_shape
        self.obs_view = np.frombuffer(self.out, np.float32, n * size, P.HEADER_BYTES).reshape(shape)
        self.final_offset = P.HEADER_BYTES + obs_bytes + 9 * n
        self.final_view = np.frombuffer(self.out, np.float32, n * size, self.final_offset)
        self.final_view = self.final_view.reshape(shape)
        self.rewards_flags = struct.Struct(f"<{n}d{n}B")
        self.rewards = [0.0] * n
        self.flags = [0] * n
        self.never_reset = set(range(n))
        self.out_view = memoryview(self.out)
        action = layout.action
        self.action_payload = P.step_payload_bytes(action, n) - n
        self.discrete_actions = isinstance(action, P.DiscreteSpace)
        if self.discrete_actions:
            self.act_n = action.n
            self.step_struct = struct.Struct(f"<{n}q{n}B")
        else:
            self.act_count = n * action.size
            self.act_shape = (n,) + layout.act_shape

    def _refuse_without_envs(self, what: str) -> None:
        if self.unsupported is not None:
            raise P.ProtocolError(P.UNSUPPORTED, self.unsupported)
        raise P.bad_frame(f"{what} on a connection without envs (its HELLO asked for 0)")

    def _reset(self, payload: memoryview) -> None:
        if self.envset is None:
            self._refuse_without_envs("RESET")
        entries = P.decode_reset(payload, self.num_envs)
        self.envset.reset(entries, self.obs_view)
        if self.never_reset:
            self.never_reset.difference_update(index for index, _ in entries)
        length = 1 + 4 * len(entries) * self.layout.obs_size
        _HEADER.pack_into(self.out, 0, length, P.OBS)
        self.sock.sendall(self.out_view[: 4 + length])

    def _step(self, payload: memoryview) -> None:
        envset = self.envset
        if envset is None:
            self._refuse_without_envs("STEP")
        if self.never_reset:
            raise P.bad_frame(
                f"STEP before the first RESET of env {min(self.never_reset)}"
                " (every env must be reset before the first STEP)"
            )
        n = self.num_envs
        split = self.action_payload
        if len(payload) != split + n:
            raise P.bad_frame(f"STEP payload of {len(payload)} bytes, expected {split + n}")
        layout = self.layout
        if self.discrete_actions:
            values = self.step_struct.unpack_from(payload)
            actions = values[:n]
            modes = values[n:]
            if min(actions) < 0 or max(actions) >= self.act_n:
                bad = next(a for a in actions if not 0 <= a < self.act_n)
                raise P.bad_frame(f"STEP action index {bad}, expected 0..{self.act_n}")
            if layout.act_start:
                start = layout.act_start
                actions = [a + start for a in actions]
        else:
            actions = np.frombuffer(payload, "<f4", self.act_count)
            actions = actions.reshape(self.act_shape).astype(layout.act_dtype)
            modes = bytes(payload[split:])
        if max(modes) > 2:
            raise P.bad_frame(f"STEP autoreset {max(modes)}, expected 0, 1 or 2")
        rewards = self.rewards
        flags = self.flags
        k = envset.step(actions, modes, self.obs_view, self.final_view, rewards, flags)
        fault = self.fault
        if fault is not None:
            self.fault = None
            self._strike(fault, rewards)
        out = self.out
        self.rewards_flags.pack_into(out, P.HEADER_BYTES + self.obs_bytes, *rewards, *flags)
        length = self.final_offset - 4 + 4 * k * layout.obs_size
        _HEADER.pack_into(out, 0, length, P.STEPPED)
        if fault == "wrong_shape":
            # One observation value fewer: everything after the observations moves 4 bytes up.
            cut = P.HEADER_BYTES + self.obs_bytes
            out[cut - 4 : 4 + length - 4] = out[cut : 4 + length]
            length -= 4
            _HEADER.pack_into(out, 0, length, P.STEPPED)
        self.sock.sendall(self.out_view[: 4 + length])

    def _strike(self, fault: str, rewards: list[float]) -> None:
        """The --fault of the connection's first STEP, before its reply is packed."""
        if fault == "die":
            os._exit(1)
        if fault == "nan_obs":
            self.obs_view.reshape(-1)[0] = np.nan
        elif fault == "inf_reward":
            rewards[0] = math.inf
        elif fault in ("stall", "oversize"):
            if fault == "oversize":
                self.sock.sendall(_HEADER.pack(OVERSIZE_LENGTH, P.STEPPED))
            # No (further) reply: read and drop whatever comes until the client closes (or
            # --idle-timeout passes).
            while self.sock.recv(65536):
                pass
            raise _Done


def _kind_name(kind: int) -> str:
    name = P.KIND_NAMES.get(kind)
    return f"0x{kind:02x}" + (f" ({name})" if name else "")


# ---- The server ----


class _Shutdown(Exception):
    pass


class EnvServer:
    def __init__(self, config: ServerConfig, host: str = "127.0.0.1", port: int = 7000):
        self.config = config
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.listener = socket.create_server((host, port), family=family, backlog=128)
        self.host = host
        self.port = self.listener.getsockname()[1]
        self.connections: set[Connection] = set()
        self.threads: set[threading.Thread] = set()
        self.lock = threading.Lock()
        self.stopping = False

    @property
    def address(self) -> str:
        return f"[{self.host}]:{self.port}" if ":" in self.host else f"{self.host}:{self.port}"

    def _run_connection(self, connection: Connection) -> None:
        try:
            connection.run()
        finally:
            with self.lock:
                self.connections.discard(connection)
                self.threads.discard(threading.current_thread())

    def serve_forever(self) -> None:
        """Accepts connections until stop() (or a signal handler raising)."""
        idle = self.config.idle_timeout
        while not self.stopping:
            try:
                sock, peer = self.listener.accept()
            except OSError:
                if self.stopping:
                    return
                continue
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            P.set_timeouts(sock, idle)
            connection = Connection(self.config, sock, f"{peer[0]}:{peer[1]}")
            thread = threading.Thread(
                target=self._run_connection, args=(connection,), daemon=True, name=str(peer)
            )
            with self.lock:
                self.connections.add(connection)
                self.threads.add(thread)
            thread.start()

    def stop(self, wait: float = 10.0) -> None:
        """Stops accepting, ends every connection (closing its envs) and waits for them."""
        self.stopping = True
        self.listener.close()
        with self.lock:
            connections = list(self.connections)
            threads = list(self.threads)
        for connection in connections:
            connection.abort()
        deadline = time.monotonic() + wait
        for thread in threads:
            thread.join(max(0.0, deadline - time.monotonic()))


def _positive_float(text: str) -> float:
    value = float(text)
    if value < 0 or math.isnan(value):
        raise argparse.ArgumentTypeError(f"not a number >= 0: {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m cp_ppo_client.env_server",
        description=(
            "Serve a Gymnasium env to cp-ppo over the env-server protocol (version 1,"
            " docs/ENV_PROTOCOL.md). Every connection gets its own vector of envs; the env is"
            " served without Gymnasium's TimeLimit, whose max_episode_steps SPEC reports."
        ),
    )
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument(
        "--env", metavar="ID", help="a registered env: gymnasium.make(ID, **options)"
    )
    which.add_argument(
        "--make",
        metavar="MODULE:FUNCTION",
        help="a function returning a gymnasium.Env, called with the options as keyword arguments",
    )
    parser.add_argument(
        "--env-option",
        metavar="KEY=VALUE",
        action="append",
        type=parse_option,
        default=[],
        help="a keyword argument for the env (repeatable); the value is parsed as JSON when it"
        " parses (false, 9.81, [1, 2]), else kept as a string",
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on (127.0.0.1)")
    parser.add_argument(
        "--port", type=int, default=7000, help="port to listen on (7000; 0 picks a free one)"
    )
    parser.add_argument(
        "--processes",
        metavar="N",
        type=int,
        nargs="?",
        const=0,
        default=None,
        help="step each connection's envs in N worker processes (N defaults to the CPU count),"
        " for slow envs; the results are the same as in the connection's thread",
    )
    parser.add_argument(
        "--max-envs",
        type=int,
        default=256,
        help="the largest num_envs a connection may ask for (256); beyond: ERROR unsupported",
    )
    parser.add_argument(
        "--idle-timeout",
        type=_positive_float,
        default=300.0,
        metavar="SECONDS",
        help="close a connection silent for this long (300; 0: never)",
    )
    parser.add_argument(
        "--max-frame",
        type=int,
        default=P.DEFAULT_SERVER_FRAME_LIMIT,
        metavar="BYTES",
        help=f"the largest frame the server accepts ({P.DEFAULT_SERVER_FRAME_LIMIT}, 64 MiB)",
    )
    parser.add_argument(
        "--fault",
        choices=FAULTS,
        metavar="KIND",
        help="testing aid, to check a client's error handling: misbehave on purpose, on every"
        " connection's first STEP (which follows its first RESET; the envs are stepped as usual)."
        " nan_obs: that STEPPED's first observation value (env 0's) is NaN; inf_reward: env 0's"
        " reward in it is +inf; wrong_shape: it carries one observation value fewer (the last"
        " of the observations left out, the frame 4 bytes shorter); oversize: instead of it"
        " only a frame header claiming 1 GiB (2^30 bytes, kind STEPPED), then nothing; stall: no"
        " reply at all (the connection stays open until the client closes it or"
        " --idle-timeout); die: the whole server exits at once with os._exit(1), no reply."
        " The later STEPs are answered as usual. bad_version: every SPEC, from the first HELLO"
        " on, says protocol version 99 (the rest of it as usual)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    processes = args.processes
    if processes is not None and processes < 0:
        print("env_server: --processes wants a number of processes >= 1", file=sys.stderr)
        return 2
    if processes == 0:
        processes = os.cpu_count() or 1
    if args.max_envs < 1:
        print("env_server: --max-envs must be at least 1", file=sys.stderr)
        return 2
    if not 16 <= args.max_frame <= 0xFFFFFFFF:
        print("env_server: --max-frame must be in 16 ..= 2^32 - 1", file=sys.stderr)
        return 2
    factory = EnvFactory(env_id=args.env, make=args.make, options=dict(args.env_option))
    factory = replace(factory, version=_env_version(factory.make))
    config = ServerConfig(
        factory=factory,
        max_envs=args.max_envs,
        idle_timeout=args.idle_timeout or None,
        max_frame=args.max_frame,
        processes=processes or 0,
        fault=args.fault,
    )
    # Make one env first: a server whose env cannot be made says so at once, not per client.
    try:
        envs, layout = make_envs(factory, 1)
        EnvSet(envs, layout).close()
    except Exception as e:  # noqa: BLE001
        print(f"env_server: the env could not be made: {_exception_text(e)}", file=sys.stderr)
        return 1
    if not layout.supported:
        print(f"env_server: warning: {layout.unsupported_message()}", file=sys.stderr)
    try:
        server = EnvServer(config, args.host, args.port)
    except OSError as e:
        print(f"env_server: cannot listen on {args.host}:{args.port}: {e}", file=sys.stderr)
        return 1

    def on_signal(signum: int, _frame: Any) -> None:
        # A second signal during the shutdown ends the process the default way.
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        raise _Shutdown

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    print(f"env_server: serving {layout.env_name} on {server.address}", flush=True)
    try:
        server.serve_forever()
    except _Shutdown:
        pass
    finally:
        server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
