from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..types import UNSET, Unset

T = TypeVar("T", bound="RegisterEnv")


@_attrs_define
class RegisterEnv:
    """A remote env to register.

    Attributes:
        name (str): The name jobs will give as `env`: 1 to 64 letters, digits and `-_.`, not a built-in
            env's.
        address (str): `host:port` of the env server; the service connects only to hosts its operator allows
            (`--allow-env-hosts`, loopback by default).
        max_episode_steps (int | None | Unset): Where the service truncates episodes (the env server serves the env
            without a time
            limit); default: the `max_episode_steps` the server reports, required when it reports
            none.
        timeout_seconds (float | None | Unset): Each reply of the env server must come within this many seconds (default
            30).
    """

    name: str
    address: str
    max_episode_steps: int | None | Unset = UNSET
    timeout_seconds: float | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        name = self.name

        address = self.address

        max_episode_steps: int | None | Unset
        if isinstance(self.max_episode_steps, Unset):
            max_episode_steps = UNSET
        else:
            max_episode_steps = self.max_episode_steps

        timeout_seconds: float | None | Unset
        if isinstance(self.timeout_seconds, Unset):
            timeout_seconds = UNSET
        else:
            timeout_seconds = self.timeout_seconds

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "name": name,
                "address": address,
            }
        )
        if max_episode_steps is not UNSET:
            field_dict["max_episode_steps"] = max_episode_steps
        if timeout_seconds is not UNSET:
            field_dict["timeout_seconds"] = timeout_seconds

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        name = d.pop("name")

        address = d.pop("address")

        def _parse_max_episode_steps(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        max_episode_steps = _parse_max_episode_steps(d.pop("max_episode_steps", UNSET))

        def _parse_timeout_seconds(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        timeout_seconds = _parse_timeout_seconds(d.pop("timeout_seconds", UNSET))

        register_env = cls(
            name=name,
            address=address,
            max_episode_steps=max_episode_steps,
            timeout_seconds=timeout_seconds,
        )

        return register_env
