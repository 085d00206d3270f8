"""The env-server protocol, version 1: the frame codec and a small blocking client.

docs/ENV_PROTOCOL.md is the contract; this module follows it field by field. Everything is
little-endian. A frame is `u32 length` (kind + payload), `u8 kind`, payload. The encoders return
whole frames (header included), the decoders take a payload (bytes or a memoryview) and raise
`ProtocolError` (code `BAD_FRAME` unless said otherwise) when it does not parse.

Hand-written (not generated from openapi/openapi.json): clients/generate.sh keeps it when it
regenerates the package. It needs numpy; gymnasium only for `space_from_gymnasium`.
"""

from __future__ import annotations

import math
import socket
import struct
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Self

import numpy as np

PROTOCOL_VERSION = 1
SUPPORTED_VERSIONS = (1,)
MAGIC = b"CPPOENV\x00"

# Frame kinds, client to server.
HELLO = 0x01
RESET = 0x02
STEP = 0x03
PING = 0x04
CLOSE = 0x05
# Server to client.
SPEC = 0x81
OBS = 0x82
STEPPED = 0x83
PONG = 0x84
CLOSED = 0x85
ERROR = 0xEE

KIND_NAMES = {
    HELLO: "HELLO",
    RESET: "RESET",
    STEP: "STEP",
    PING: "PING",
    CLOSE: "CLOSE",
    SPEC: "SPEC",
    OBS: "OBS",
    STEPPED: "STEPPED",
    PONG: "PONG",
    CLOSED: "CLOSED",
    ERROR: "ERROR",
}

# ERROR codes.
BAD_FRAME = 1
VERSION = 2
ENV_ERROR = 3
MAKE_FAILED = 4
UNSUPPORTED = 5

ERROR_NAMES = {
    BAD_FRAME: "bad_frame",
    VERSION: "version",
    ENV_ERROR: "env_error",
    MAKE_FAILED: "make_failed",
    UNSUPPORTED: "unsupported",
}

# STEP's autoreset values.
AUTORESET_NONE = 0
AUTORESET_IF_DONE = 1
AUTORESET_ALWAYS = 2

# STEPPED's flag bits.
FLAG_TERMINATED = 1
FLAG_TRUNCATED = 2
FLAG_RESET = 4

# Space tags.
TAG_DISCRETE = 0
TAG_BOX = 1
TAG_UNSUPPORTED = 255

DEFAULT_SERVER_FRAME_LIMIT = 64 * 1024 * 1024
# The client's limit is the largest STEPPED of its vector plus this margin.
CLIENT_FRAME_MARGIN = 64 * 1024
# Until it knows the spaces (the SPEC, whose Box bounds can be large), the client allows this.
CLIENT_SPEC_FRAME_LIMIT = DEFAULT_SERVER_FRAME_LIMIT + CLIENT_FRAME_MARGIN
MAX_STRING_BYTES = 0xFFFF
HELLO_PAYLOAD_BYTES = 8 + 2 + 4
RESET_ENTRY_BYTES = 4 + 1 + 8

_HEADER = struct.Struct("<IB")
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_I64 = struct.Struct("<q")
_RESET_ENTRY = struct.Struct("<IBQ")
_HELLO = struct.Struct("<8sHI")

HEADER_BYTES = _HEADER.size  # 5: u32 length + u8 kind


class ProtocolError(Exception):
    """A frame that is not one of this protocol's (or out of order): `code` is the ERROR code
    a server answers it with."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code
        self.message = message


class EnvServerError(Exception):
    """The server answered with an ERROR frame."""

    def __init__(self, code: int, message: str):
        super().__init__(f"{ERROR_NAMES.get(code, f'error {code}')}: {message}")
        self.code = code
        self.message = message


def bad_frame(message: str) -> ProtocolError:
    return ProtocolError(BAD_FRAME, message)


# ---- Spaces ----


@dataclass(frozen=True)
class DiscreteSpace:
    """Indices 0..n on the wire (the server maps them to the env's start..start + n)."""

    n: int

    @property
    def size(self) -> int:
        """Values per env on the wire: one index."""
        return 1


@dataclass(frozen=True, eq=False)
class BoxSpace:
    dtype: str
    shape: tuple[int, ...]
    low: np.ndarray  # float64, flat (C order)
    high: np.ndarray

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, BoxSpace)
            and self.dtype == other.dtype
            and tuple(self.shape) == tuple(other.shape)
            and np.array_equal(self.low, other.low)
            and np.array_equal(self.high, other.high)
        )

    def __hash__(self) -> int:
        return hash((self.dtype, tuple(self.shape)))


@dataclass(frozen=True)
class UnsupportedSpace:
    description: str

    @property
    def size(self) -> int:
        raise ValueError(f"an unsupported space has no wire size: {self.description}")


Space = DiscreteSpace | BoxSpace | UnsupportedSpace


def describe_space(space: Any) -> str:
    """A gymnasium space's description for the Unsupported tag, e.g. "Dict('a': Box(...))"."""
    try:
        text = str(space)
    except Exception:  # noqa: BLE001 - a space whose __str__ fails still gets a description
        text = ""
    return text or type(space).__name__


def space_from_gymnasium(space: Any) -> tuple[Space, int]:
    """The wire space of a gymnasium space, and the Discrete start (0 for the others)."""
    from gymnasium import spaces

    if isinstance(space, spaces.Discrete):
        return DiscreteSpace(int(space.n)), int(space.start)
    if isinstance(space, spaces.Box):
        low = np.asarray(space.low, dtype=np.float64).reshape(-1)
        high = np.asarray(space.high, dtype=np.float64).reshape(-1)
        if np.isnan(low).any() or np.isnan(high).any():
            return UnsupportedSpace(f"{describe_space(space)} (NaN bounds)"), 0
        shape = tuple(int(d) for d in space.shape)
        if len(shape) > 255 or any(d > 0xFFFFFFFF for d in shape):
            return UnsupportedSpace(f"{describe_space(space)} (too many dimensions)"), 0
        return BoxSpace(np.dtype(space.dtype).name, shape, low, high), 0
    return UnsupportedSpace(describe_space(space)), 0


def _string(text: str) -> bytes:
    data = text.encode("utf-8")
    if len(data) > MAX_STRING_BYTES:
        data = data[:MAX_STRING_BYTES].decode("utf-8", "ignore").encode("utf-8")
    return _U16.pack(len(data)) + data


def encode_space(space: Space) -> bytes:
    if isinstance(space, DiscreteSpace):
        return bytes([TAG_DISCRETE]) + _I64.pack(space.n)
    if isinstance(space, BoxSpace):
        low = np.asarray(space.low, dtype="<f8").reshape(-1)
        high = np.asarray(space.high, dtype="<f8").reshape(-1)
        if low.size != space.size or high.size != space.size:
            raise ValueError("a Box's bounds must have prod(shape) values")
        return b"".join(
            [
                bytes([TAG_BOX]),
                _string(space.dtype),
                bytes([len(space.shape)]),
                struct.pack(f"<{len(space.shape)}I", *space.shape),
                low.tobytes(),
                high.tobytes(),
            ]
        )
    return bytes([TAG_UNSUPPORTED]) + _string(space.description)


class _Cursor:
    """Reads a payload front to back; every read past its end is a bad frame."""

    __slots__ = ("data", "pos", "what")

    def __init__(self, data: bytes | memoryview, what: str):
        self.data = data
        self.pos = 0
        self.what = what

    def take(self, n: int) -> int:
        pos = self.pos
        if n < 0 or pos + n > len(self.data):
            raise bad_frame(f"{self.what} payload is cut short ({len(self.data)} bytes)")
        self.pos = pos + n
        return pos

    def unpack(self, st: struct.Struct) -> tuple:
        return st.unpack_from(self.data, self.take(st.size))

    def u8(self) -> int:
        return self.data[self.take(1)]

    def u16(self) -> int:
        return self.unpack(_U16)[0]

    def u32(self) -> int:
        return self.unpack(_U32)[0]

    def u64(self) -> int:
        return self.unpack(_U64)[0]

    def i64(self) -> int:
        return self.unpack(_I64)[0]

    def string(self) -> str:
        n = self.u16()
        start = self.take(n)
        try:
            return bytes(self.data[start : start + n]).decode("utf-8")
        except UnicodeDecodeError as e:
            raise bad_frame(f"{self.what}: a string is not UTF-8") from e

    def array(self, dtype: str, count: int) -> np.ndarray:
        itemsize = np.dtype(dtype).itemsize
        start = self.take(count * itemsize)
        return np.frombuffer(self.data, dtype=dtype, count=count, offset=start).copy()

    def space(self) -> Space:
        tag = self.u8()
        if tag == TAG_DISCRETE:
            n = self.i64()
            if n < 1:
                raise bad_frame(f"{self.what}: Discrete n = {n}")
            return DiscreteSpace(n)
        if tag == TAG_BOX:
            dtype = self.string()
            ndim = self.u8()
            shape = tuple(self.u32() for _ in range(ndim))
            size = math.prod(shape)
            low = self.array("<f8", size)
            high = self.array("<f8", size)
            if np.isnan(low).any() or np.isnan(high).any():
                raise bad_frame(f"{self.what}: a Box bound is NaN")
            return BoxSpace(dtype, shape, low, high)
        if tag == TAG_UNSUPPORTED:
            return UnsupportedSpace(self.string())
        raise bad_frame(f"{self.what}: unknown space tag {tag}")

    def end(self) -> None:
        if self.pos != len(self.data):
            raise bad_frame(
                f"{self.what} payload has {len(self.data) - self.pos} bytes too many"
                f" ({len(self.data)} bytes)"
            )


def decode_space(data: bytes | memoryview) -> Space:
    cursor = _Cursor(data, "space")
    space = cursor.space()
    cursor.end()
    return space


# ---- Frames ----


def frame(kind: int, payload: bytes = b"") -> bytes:
    return _HEADER.pack(1 + len(payload), kind) + payload


def encode_hello(num_envs: int, version: int = PROTOCOL_VERSION) -> bytes:
    return frame(HELLO, _HELLO.pack(MAGIC, version, num_envs))


def decode_hello(payload: bytes | memoryview) -> tuple[int, int]:
    """(version, num_envs). The magic is checked first, then the version (ERROR `version`
    when this module does not speak it, whatever follows), then the v1 payload's size."""
    if len(payload) < 10:
        raise bad_frame(f"HELLO payload of {len(payload)} bytes, expected {HELLO_PAYLOAD_BYTES}")
    magic = bytes(payload[:8])
    if magic != MAGIC:
        raise bad_frame(f"wrong magic {magic!r} in HELLO, expected {MAGIC!r}")
    (version,) = _U16.unpack_from(payload, 8)
    if version not in SUPPORTED_VERSIONS:
        speaks = ", ".join(str(v) for v in SUPPORTED_VERSIONS)
        raise ProtocolError(
            VERSION,
            f"protocol version {version} is not supported: this server speaks version {speaks}",
        )
    if len(payload) != HELLO_PAYLOAD_BYTES:
        raise bad_frame(f"HELLO payload of {len(payload)} bytes, expected {HELLO_PAYLOAD_BYTES}")
    (num_envs,) = _U32.unpack_from(payload, 10)
    return version, num_envs


ResetEntry = tuple[int, int | None]


def encode_reset(entries: Iterable[ResetEntry]) -> bytes:
    """entries: (env index, seed or None), in the order the envs are to be reset."""
    entries = list(entries)
    parts = [_U32.pack(len(entries))]
    for index, seed in entries:
        parts.append(
            _RESET_ENTRY.pack(index, 0 if seed is None else 1, 0 if seed is None else seed)
        )
    return frame(RESET, b"".join(parts))


def decode_reset(payload: bytes | memoryview, num_envs: int) -> list[ResetEntry]:
    if len(payload) < 4:
        raise bad_frame(f"RESET payload of {len(payload)} bytes")
    (count,) = _U32.unpack_from(payload, 0)
    if not 1 <= count <= num_envs:
        raise bad_frame(f"RESET of {count} envs, expected 1 ..= num_envs ({num_envs})")
    if len(payload) != 4 + RESET_ENTRY_BYTES * count:
        raise bad_frame(
            f"RESET payload of {len(payload)} bytes, expected {4 + RESET_ENTRY_BYTES * count}"
            f" for {count} envs"
        )
    entries: list[ResetEntry] = []
    seen: set[int] = set()
    for i in range(count):
        index, has_seed, seed = _RESET_ENTRY.unpack_from(payload, 4 + RESET_ENTRY_BYTES * i)
        if index >= num_envs:
            raise bad_frame(f"RESET of env {index}, beyond num_envs ({num_envs})")
        if index in seen:
            raise bad_frame(f"RESET names env {index} twice")
        if has_seed > 1:
            raise bad_frame(f"RESET has_seed = {has_seed} for env {index}, expected 0 or 1")
        seen.add(index)
        entries.append((index, seed if has_seed else None))
    return entries


def action_wire_dtype(space: Space) -> str:
    if isinstance(space, DiscreteSpace):
        return "<i8"
    if isinstance(space, BoxSpace):
        return "<f4"
    raise ValueError(f"no actions in an unsupported space: {space.description}")


def action_bytes(space: Space) -> int:
    """Bytes of one env's action on the wire."""
    return 8 if isinstance(space, DiscreteSpace) else 4 * space.size


def step_payload_bytes(action_space: Space, num_envs: int) -> int:
    return num_envs * (action_bytes(action_space) + 1)


def encode_step(action_space: Space, num_envs: int, actions: Any, autoreset: Any) -> bytes:
    """actions: num_envs indices (Discrete) or num_envs * size floats (Box), any array shape;
    autoreset: one value for every env or one per env."""
    wire = np.asarray(actions).astype(action_wire_dtype(action_space)).reshape(-1)
    per_env = 1 if isinstance(action_space, DiscreteSpace) else action_space.size
    if wire.size != num_envs * per_env:
        raise ValueError(f"{wire.size} action values, expected {num_envs * per_env}")
    modes = np.broadcast_to(np.asarray(autoreset, dtype=np.uint8), (num_envs,))
    return frame(STEP, wire.tobytes() + modes.tobytes())


def decode_step(
    payload: bytes | memoryview, action_space: Space, num_envs: int
) -> tuple[np.ndarray, bytes]:
    """(actions: int64 [num_envs] or float32 [num_envs, size], autoreset bytes)."""
    expected = step_payload_bytes(action_space, num_envs)
    if len(payload) != expected:
        raise bad_frame(f"STEP payload of {len(payload)} bytes, expected {expected}")
    n_actions = expected - num_envs
    if isinstance(action_space, DiscreteSpace):
        actions = np.frombuffer(payload, "<i8", num_envs).copy()
    else:
        actions = np.frombuffer(payload, "<f4", num_envs * action_space.size).copy()
        actions = actions.reshape(num_envs, action_space.size)
    modes = bytes(payload[n_actions:])
    if modes and max(modes) > AUTORESET_ALWAYS:
        raise bad_frame(f"STEP autoreset {max(modes)}, expected 0, 1 or 2")
    return actions, modes


def encode_ping(nonce: int) -> bytes:
    return frame(PING, _U64.pack(nonce))


def decode_ping(payload: bytes | memoryview) -> int:
    if len(payload) != 8:
        raise bad_frame(f"PING payload of {len(payload)} bytes, expected 8")
    return _U64.unpack_from(payload)[0]


def encode_close() -> bytes:
    return frame(CLOSE)


def decode_empty(payload: bytes | memoryview, name: str) -> None:
    if len(payload) != 0:
        raise bad_frame(f"{name} payload of {len(payload)} bytes, expected none")


@dataclass(frozen=True)
class Spec:
    version: int
    env_name: str
    env_version: str
    max_episode_steps: int
    observation_space: Space
    action_space: Space
    frame_limit: int


def encode_spec(spec: Spec) -> bytes:
    payload = b"".join(
        [
            _U16.pack(spec.version),
            _string(spec.env_name),
            _string(spec.env_version),
            _U32.pack(min(max(spec.max_episode_steps, 0), 0xFFFFFFFF)),
            encode_space(spec.observation_space),
            encode_space(spec.action_space),
            _U32.pack(spec.frame_limit),
        ]
    )
    return frame(SPEC, payload)


def decode_spec(payload: bytes | memoryview) -> Spec:
    cursor = _Cursor(payload, "SPEC")
    spec = Spec(
        version=cursor.u16(),
        env_name=cursor.string(),
        env_version=cursor.string(),
        max_episode_steps=cursor.u32(),
        observation_space=cursor.space(),
        action_space=cursor.space(),
        frame_limit=cursor.u32(),
    )
    cursor.end()
    return spec


def encode_obs(observations: Any) -> bytes:
    return frame(OBS, np.ascontiguousarray(observations, dtype="<f4").tobytes())


def decode_obs(payload: bytes | memoryview, count: int, obs_size: int) -> np.ndarray:
    """float32 [count, obs_size] (a read-only view of a copy of the payload)."""
    if len(payload) != 4 * count * obs_size:
        raise bad_frame(
            f"wrong shape: OBS payload of {len(payload)} bytes, expected {4 * count * obs_size}"
            f" ({count} envs of {obs_size} values)"
        )
    return np.frombuffer(bytes(payload), "<f4", count * obs_size).reshape(count, obs_size)


class Stepped(NamedTuple):
    obs: np.ndarray  # float32 [num_envs, obs_size]
    rewards: np.ndarray  # float64 [num_envs]
    flags: np.ndarray  # uint8 [num_envs]
    final_obs: np.ndarray  # float32 [envs with FLAG_RESET, obs_size], in env order


def encode_stepped(obs: Any, rewards: Any, flags: Any, final_obs: Any) -> bytes:
    return frame(
        STEPPED,
        b"".join(
            [
                np.ascontiguousarray(obs, dtype="<f4").tobytes(),
                np.ascontiguousarray(rewards, dtype="<f8").tobytes(),
                np.ascontiguousarray(flags, dtype=np.uint8).tobytes(),
                np.ascontiguousarray(final_obs, dtype="<f4").tobytes(),
            ]
        ),
    )


# Flag values with FLAG_RESET set, for counting them with bytes.translate.
_RESET_FLAG_VALUES = bytes(v for v in range(256) if v & FLAG_RESET)


def decode_stepped(payload: bytes | memoryview, num_envs: int, obs_size: int) -> Stepped:
    """The STEPPED's arrays: read-only numpy views of one copy of the payload."""
    obs_bytes = 4 * num_envs * obs_size
    fixed = obs_bytes + 9 * num_envs
    size = len(payload)
    if size < fixed:
        raise bad_frame(f"wrong shape: STEPPED payload of {size} bytes, at least {fixed} expected")
    data = bytes(payload)
    flag_bytes = data[fixed - num_envs : fixed]
    resets = num_envs - len(flag_bytes.translate(None, _RESET_FLAG_VALUES))
    if size != fixed + 4 * resets * obs_size:
        raise bad_frame(
            f"wrong shape: STEPPED payload of {size} bytes, expected"
            f" {fixed + 4 * resets * obs_size} ({num_envs} envs of {obs_size} values,"
            f" {resets} reset)"
        )
    return Stepped(
        np.frombuffer(data, "<f4", num_envs * obs_size).reshape(num_envs, obs_size),
        np.frombuffer(data, "<f8", num_envs, obs_bytes),
        np.frombuffer(flag_bytes, np.uint8),
        np.frombuffer(data, "<f4", resets * obs_size, fixed).reshape(resets, obs_size),
    )


def encode_pong(nonce: int) -> bytes:
    return frame(PONG, _U64.pack(nonce))


def decode_pong(payload: bytes | memoryview) -> int:
    if len(payload) != 8:
        raise bad_frame(f"PONG payload of {len(payload)} bytes, expected 8")
    return _U64.unpack_from(payload)[0]


def encode_closed() -> bytes:
    return frame(CLOSED)


def encode_error(code: int, message: str) -> bytes:
    return frame(ERROR, _U16.pack(code) + _string(message))


def decode_error(payload: bytes | memoryview) -> tuple[int, str]:
    cursor = _Cursor(payload, "ERROR")
    code = cursor.u16()
    message = cursor.string()
    cursor.end()
    return code, message


def stepped_limit(spec: Spec, num_envs: int) -> int:
    """The client's frame limit for a vector of num_envs: its largest STEPPED (every env
    reset) plus CLIENT_FRAME_MARGIN."""
    obs_size = spec.observation_space.size
    return 1 + 8 * num_envs * obs_size + 9 * num_envs + CLIENT_FRAME_MARGIN


def set_timeouts(sock: socket.socket, seconds: float | None) -> None:
    """Bounds each recv and send of a blocking socket to `seconds` (None: no bound) with
    SO_RCVTIMEO and SO_SNDTIMEO, which cost nothing per call where settimeout() polls before
    each. A call that times out raises an OSError (BlockingIOError, EAGAIN). Falls back to
    settimeout() where the options cannot be set."""
    sock.settimeout(None)
    if seconds is None:
        return
    try:
        if sys.platform == "win32":
            value = struct.pack("<I", max(1, round(seconds * 1000)))
        else:
            whole = int(seconds)
            micros = max(0 if whole else 1, round((seconds - whole) * 1e6))
            value = struct.pack("@ll", whole, min(micros, 999_999))
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, value)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDTIMEO, value)
    except (OSError, AttributeError, struct.error):
        sock.settimeout(seconds)


class FrameReader:
    """Reads frames from a blocking socket into one reusable buffer.

    `read_frame()` returns (kind, payload) with the payload a memoryview into the buffer, valid
    until the next call, or None when the peer closed at a frame boundary. A length of 0 or
    beyond `limit` raises ProtocolError("oversize frame ...") as soon as the length is read;
    the peer closing inside a frame raises ConnectionError.
    """

    __slots__ = ("_buf", "_end", "_start", "_view", "limit", "sock")

    def __init__(self, sock: socket.socket, limit: int, initial: int = 64 * 1024):
        self.sock = sock
        self.limit = limit
        self._buf = bytearray(initial)
        self._view = memoryview(self._buf)
        self._start = 0
        self._end = 0

    def _fill(self, need: int) -> bool:
        """Makes `need` bytes available from _start; False on EOF before any byte."""
        if self._start + need > len(self._buf):
            avail = self._end - self._start
            if need <= len(self._buf):
                self._buf[:avail] = self._buf[self._start : self._end]
            else:
                bigger = bytearray(max(need, 2 * len(self._buf)))
                bigger[:avail] = self._view[self._start : self._end]
                self._buf = bigger
                self._view = memoryview(bigger)
            self._start = 0
            self._end = avail
        while self._end - self._start < need:
            got = self.sock.recv_into(self._view[self._end :])
            if got == 0:
                if self._end == self._start:
                    return False
                raise ConnectionError("the peer closed the connection inside a frame")
            self._end += got
        return True

    def read_frame(self) -> tuple[int, memoryview] | None:
        if self._end - self._start < 4 and not self._fill(4):
            return None
        (length,) = _U32.unpack_from(self._buf, self._start)
        if length == 0:
            raise bad_frame("a frame of length 0 (a frame has at least its kind)")
        if length > self.limit:
            raise bad_frame(f"oversize frame: {length} bytes, the limit is {self.limit}")
        total = 4 + length
        if self._end - self._start < total:
            self._fill(total)
        start = self._start
        kind = self._buf[start + 4]
        payload = self._view[start + 5 : start + total]
        start += total
        if start == self._end:
            self._start = self._end = 0
        else:
            self._start = start
        return kind, payload


def parse_address(address: str | tuple[str, int]) -> tuple[str, int]:
    """Splits "HOST:PORT" (or "[V6]:PORT") into (host, port)."""
    if isinstance(address, tuple):
        return address
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"not HOST:PORT: {address!r}")
    return host.strip("[]") or "127.0.0.1", int(port)


class Client:
    """A blocking client of one env server connection (for tests, benchmarks and scripts).

        client = Client(); client.connect("127.0.0.1:7000")
        spec = client.hello(8)
        obs = client.reset([(i, i) for i in range(8)])       # float32 [8, obs_size]
        obs, rewards, flags, final_obs = client.step(actions, autoreset=1)
        client.close()

    An ERROR from the server raises EnvServerError (the server has closed the connection).
    """

    def __init__(self, timeout: float | None = 30.0):
        self.timeout = timeout
        self.sock: socket.socket | None = None
        self.reader: FrameReader | None = None
        self.spec: Spec | None = None
        self.num_envs = 0
        self._step_frame: bytearray | None = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.disconnect()

    def connect(self, address: str | tuple[str, int], connect_timeout: float = 5.0) -> Self:
        host, port = parse_address(address)
        sock = socket.create_connection((host, port), timeout=connect_timeout)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        set_timeouts(sock, self.timeout)
        self.sock = sock
        self.reader = FrameReader(sock, CLIENT_SPEC_FRAME_LIMIT)
        return self

    def disconnect(self) -> None:
        """Closes the socket without CLOSE."""
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    # -- raw access, for tests --

    def send_raw(self, data: bytes) -> None:
        assert self.sock is not None, "not connected"
        self.sock.sendall(data)

    def read_frame(self) -> tuple[int, bytes] | None:
        """The next frame as (kind, payload bytes), None when the server closed."""
        assert self.reader is not None, "not connected"
        got = self.reader.read_frame()
        return None if got is None else (got[0], bytes(got[1]))

    def _reply(self, kind: int) -> memoryview:
        assert self.reader is not None, "not connected"
        try:
            got = self.reader.read_frame()
        except (TimeoutError, BlockingIOError) as e:
            raise TimeoutError(f"no reply within {self.timeout} s") from e
        if got is None:
            raise ConnectionError("the env server closed the connection")
        got_kind, payload = got
        if got_kind == ERROR:
            code, message = decode_error(payload)
            raise EnvServerError(code, message)
        if got_kind != kind:
            name = KIND_NAMES.get(got_kind, f"0x{got_kind:02x}")
            raise bad_frame(f"expected {KIND_NAMES[kind]}, got {name}")
        return payload

    # -- the conversation --

    def hello(self, num_envs: int, version: int = PROTOCOL_VERSION) -> Spec:
        self.send_raw(encode_hello(num_envs, version))
        spec = decode_spec(self._reply(SPEC))
        self.spec = spec
        self.num_envs = num_envs
        if not isinstance(spec.observation_space, UnsupportedSpace):
            self._obs_size = spec.observation_space.size
        if num_envs and not isinstance(spec.observation_space, UnsupportedSpace):
            assert self.reader is not None
            self.reader.limit = stepped_limit(spec, num_envs)
        if num_envs and not isinstance(spec.action_space, UnsupportedSpace):
            self._prepare_step()
        return spec

    def _prepare_step(self) -> None:
        assert self.spec is not None
        n = self.num_envs
        space = self.spec.action_space
        length = 1 + step_payload_bytes(space, n)
        buf = bytearray(4 + length)
        _HEADER.pack_into(buf, 0, length, STEP)
        per_env = 1 if isinstance(space, DiscreteSpace) else space.size
        self._step_frame = buf
        self._step_actions = np.frombuffer(buf, action_wire_dtype(space), n * per_env, HEADER_BYTES)
        self._step_modes = np.frombuffer(buf, np.uint8, n, HEADER_BYTES + n * action_bytes(space))

    @property
    def obs_size(self) -> int:
        assert self.spec is not None, "no HELLO yet"
        return self._obs_size

    def reset(self, entries: Sequence[ResetEntry]) -> np.ndarray:
        """Resets (index, seed or None) in that order: their observations, float32
        [len(entries), obs_size]."""
        self.send_raw(encode_reset(entries))
        return decode_obs(self._reply(OBS), len(entries), self.obs_size)

    def reset_all(self, seed: int | None = None) -> np.ndarray:
        """Resets every env, env i with seed + i (or unseeded)."""
        return self.reset([(i, None if seed is None else seed + i) for i in range(self.num_envs)])

    def step(self, actions: Any, autoreset: Any = AUTORESET_IF_DONE) -> Stepped:
        """actions: num_envs indices or num_envs * size floats; autoreset: 0, 1 or 2 for every
        env, or one per env. Returns (obs, rewards, flags, final_obs), read-only arrays."""
        if self._step_frame is None:
            raise RuntimeError("no STEP before a HELLO with envs")
        values = np.asarray(actions)
        if values.size != self._step_actions.size:
            raise ValueError(f"{values.size} action values, expected {self._step_actions.size}")
        self._step_actions[:] = values.reshape(-1)
        self._step_modes[:] = autoreset
        self.sock.sendall(self._step_frame)  # type: ignore[union-attr]
        return decode_stepped(self._reply(STEPPED), self.num_envs, self._obs_size)

    def ping(self, nonce: int = 0) -> int:
        self.send_raw(encode_ping(nonce))
        got = decode_pong(self._reply(PONG))
        if got != nonce:
            raise bad_frame(f"PONG nonce {got}, the PING's was {nonce}")
        return got

    def close(self) -> None:
        """CLOSE, wait for CLOSED, close the socket."""
        if self.sock is None:
            return
        try:
            self.send_raw(encode_close())
            decode_empty(self._reply(CLOSED), "CLOSED")
        finally:
            self.disconnect()
