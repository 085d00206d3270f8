"""Follow a job's WebSocket `GET /jobs/{id}/stream` with the generated client's types.

The generator covers the REST routes but not the WebSocket nor its message union
(`StreamMessage`), so this module does both by hand: it connects with the base URL and
headers (the bearer token included) of a `cp_ppo_client` client, and yields each message as
the generated model of its `type`.

    from cp_ppo_client import Client
    from cp_ppo_stream import stream

    for message in stream(Client(base_url="http://127.0.0.1:8080"), job_id=1):
        print(message)
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass

from websockets.sync.client import connect

from cp_ppo_client import AuthenticatedClient, Client
from cp_ppo_client.models import CalibrationRecord, CheckpointInfo, MetricPoint, StatusEvent


@dataclass(frozen=True)
class Log:
    """A line of the job's log."""

    message: str


@dataclass(frozen=True)
class Lagged:
    """This subscriber fell behind and `missed` events were dropped; the server re-sends the
    metric points it missed next, so a consumer only has to keep reading."""

    missed: int


StreamMessage = MetricPoint | StatusEvent | CheckpointInfo | CalibrationRecord | Log | Lagged


def parse_message(text: str) -> StreamMessage:
    """One WebSocket text message as the model its `type` names."""
    fields = json.loads(text)
    kind = fields.pop("type")
    if kind == "metric":
        return MetricPoint.from_dict(fields)
    if kind == "status":
        return StatusEvent.from_dict(fields)
    if kind == "checkpoint":
        return CheckpointInfo.from_dict(fields)
    if kind == "calibration":
        return CalibrationRecord.from_dict(fields)
    if kind == "log":
        return Log(message=fields["message"])
    if kind == "lagged":
        return Lagged(missed=fields["missed"])
    raise ValueError(f"unknown stream message type {kind!r}")


def stream(
    client: Client | AuthenticatedClient, job_id: int, open_timeout: float = 10.0
) -> Iterator[StreamMessage]:
    """The job's stored history (a status, its checkpoints, every metric point), then its live
    events, up to the terminal status after which the server closes the socket."""
    http = client.get_httpx_client()
    url = http.base_url.copy_with(
        scheme="wss" if http.base_url.scheme == "https" else "ws",
        raw_path=http.base_url.raw_path.rstrip(b"/") + f"/jobs/{job_id}/stream".encode(),
    )
    # The Authorization header an AuthenticatedClient adds to its requests.
    headers = {k: v for k, v in http.headers.items() if k.lower() == "authorization"}
    with connect(str(url), additional_headers=headers, open_timeout=open_timeout) as socket:
        for text in socket:
            yield parse_message(text)
