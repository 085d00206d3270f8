from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.wire_space_type_0 import WireSpaceType0
    from ..models.wire_space_type_1 import WireSpaceType1
    from ..models.wire_space_type_2 import WireSpaceType2


T = TypeVar("T", bound="Registration")


@_attrs_define
class Registration:
    """A registered remote env, as stored: where it is and what it serves.

    Attributes:
        name (str): The name jobs use.
        address (str): `host:port` of the env server.
        env_name (str): The env's own name and version, as its server reported them.
        env_version (str):
        observation_space (WireSpaceType0 | WireSpaceType1 | WireSpaceType2): A space as the env server describes it.
        action_space (WireSpaceType0 | WireSpaceType1 | WireSpaceType2): A space as the env server describes it.
        max_episode_steps (int): Where the service truncates an episode in training (the server's env has no TimeLimit).
        timeout_seconds (float): Each reply must come within this many seconds.
    """

    name: str
    address: str
    env_name: str
    env_version: str
    observation_space: WireSpaceType0 | WireSpaceType1 | WireSpaceType2
    action_space: WireSpaceType0 | WireSpaceType1 | WireSpaceType2
    max_episode_steps: int
    timeout_seconds: float
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.wire_space_type_0 import WireSpaceType0
        from ..models.wire_space_type_1 import WireSpaceType1

        name = self.name

        address = self.address

        env_name = self.env_name

        env_version = self.env_version

        observation_space: dict[str, Any]
        if isinstance(self.observation_space, WireSpaceType0) or isinstance(
            self.observation_space, WireSpaceType1
        ):
            observation_space = self.observation_space.to_dict()
        else:
            observation_space = self.observation_space.to_dict()

        action_space: dict[str, Any]
        if isinstance(self.action_space, WireSpaceType0) or isinstance(
            self.action_space, WireSpaceType1
        ):
            action_space = self.action_space.to_dict()
        else:
            action_space = self.action_space.to_dict()

        max_episode_steps = self.max_episode_steps

        timeout_seconds = self.timeout_seconds

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "name": name,
                "address": address,
                "env_name": env_name,
                "env_version": env_version,
                "observation_space": observation_space,
                "action_space": action_space,
                "max_episode_steps": max_episode_steps,
                "timeout_seconds": timeout_seconds,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.wire_space_type_0 import WireSpaceType0
        from ..models.wire_space_type_1 import WireSpaceType1
        from ..models.wire_space_type_2 import WireSpaceType2

        d = dict(src_dict)
        name = d.pop("name")

        address = d.pop("address")

        env_name = d.pop("env_name")

        env_version = d.pop("env_version")

        def _parse_observation_space(
            data: object,
        ) -> WireSpaceType0 | WireSpaceType1 | WireSpaceType2:
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                componentsschemas_wire_space_type_0 = WireSpaceType0.from_dict(data)

                return componentsschemas_wire_space_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                componentsschemas_wire_space_type_1 = WireSpaceType1.from_dict(data)

                return componentsschemas_wire_space_type_1
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            if not isinstance(data, dict):
                raise TypeError()
            componentsschemas_wire_space_type_2 = WireSpaceType2.from_dict(data)

            return componentsschemas_wire_space_type_2

        observation_space = _parse_observation_space(d.pop("observation_space"))

        def _parse_action_space(
            data: object,
        ) -> WireSpaceType0 | WireSpaceType1 | WireSpaceType2:
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                componentsschemas_wire_space_type_0 = WireSpaceType0.from_dict(data)

                return componentsschemas_wire_space_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                componentsschemas_wire_space_type_1 = WireSpaceType1.from_dict(data)

                return componentsschemas_wire_space_type_1
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            if not isinstance(data, dict):
                raise TypeError()
            componentsschemas_wire_space_type_2 = WireSpaceType2.from_dict(data)

            return componentsschemas_wire_space_type_2

        action_space = _parse_action_space(d.pop("action_space"))

        max_episode_steps = d.pop("max_episode_steps")

        timeout_seconds = d.pop("timeout_seconds")

        registration = cls(
            name=name,
            address=address,
            env_name=env_name,
            env_version=env_version,
            observation_space=observation_space,
            action_space=action_space,
            max_episode_steps=max_episode_steps,
            timeout_seconds=timeout_seconds,
        )

        registration.additional_properties = d
        return registration

    @property
    def additional_keys(self) -> list[str]:
        return list(self.additional_properties.keys())

    def __getitem__(self, key: str) -> Any:
        return self.additional_properties[key]

    def __setitem__(self, key: str, value: Any) -> None:
        self.additional_properties[key] = value

    def __delitem__(self, key: str) -> None:
        del self.additional_properties[key]

    def __contains__(self, key: str) -> bool:
        return key in self.additional_properties
