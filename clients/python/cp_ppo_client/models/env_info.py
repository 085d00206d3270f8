from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.env_kind import EnvKind
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.env_info_action_space import EnvInfoActionSpace
    from ..models.env_info_observation_space import EnvInfoObservationSpace
    from ..models.env_info_options import EnvInfoOptions
    from ..models.registration import Registration
    from ..models.train_config import TrainConfig


T = TypeVar("T", bound="EnvInfo")


@_attrs_define
class EnvInfo:
    """
    Attributes:
        id (str): The name a job's `env` gives.
        kind (EnvKind): Where an env runs.
        observation_space (EnvInfoObservationSpace): As the agent sees it: a Box of the flattened values (a Discrete
            observation one-hot).
        action_space (EnvInfoActionSpace):
        max_episode_steps (int):
        options (EnvInfoOptions): The options a job's `env_options` may set, with Gymnasium's defaults (empty when
            `gymnasium.make` takes none, and for a remote env, whose server sets them).
        preset (TrainConfig): A complete, validated training configuration. Names follow Stable-Baselines3.
        remote (None | Registration | Unset):
        created_at (None | str | Unset): When a remote env was registered.
    """

    id: str
    kind: EnvKind
    observation_space: EnvInfoObservationSpace
    action_space: EnvInfoActionSpace
    max_episode_steps: int
    options: EnvInfoOptions
    preset: TrainConfig
    remote: None | Registration | Unset = UNSET
    created_at: None | str | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.registration import Registration

        id = self.id

        kind = self.kind.value

        observation_space = self.observation_space.to_dict()

        action_space = self.action_space.to_dict()

        max_episode_steps = self.max_episode_steps

        options = self.options.to_dict()

        preset = self.preset.to_dict()

        remote: dict[str, Any] | None | Unset
        if isinstance(self.remote, Unset):
            remote = UNSET
        elif isinstance(self.remote, Registration):
            remote = self.remote.to_dict()
        else:
            remote = self.remote

        created_at: None | str | Unset
        if isinstance(self.created_at, Unset):
            created_at = UNSET
        else:
            created_at = self.created_at

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "id": id,
                "kind": kind,
                "observation_space": observation_space,
                "action_space": action_space,
                "max_episode_steps": max_episode_steps,
                "options": options,
                "preset": preset,
            }
        )
        if remote is not UNSET:
            field_dict["remote"] = remote
        if created_at is not UNSET:
            field_dict["created_at"] = created_at

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.env_info_action_space import EnvInfoActionSpace
        from ..models.env_info_observation_space import EnvInfoObservationSpace
        from ..models.env_info_options import EnvInfoOptions
        from ..models.registration import Registration
        from ..models.train_config import TrainConfig

        d = dict(src_dict)
        id = d.pop("id")

        kind = EnvKind(d.pop("kind"))

        observation_space = EnvInfoObservationSpace.from_dict(
            d.pop("observation_space")
        )

        action_space = EnvInfoActionSpace.from_dict(d.pop("action_space"))

        max_episode_steps = d.pop("max_episode_steps")

        options = EnvInfoOptions.from_dict(d.pop("options"))

        preset = TrainConfig.from_dict(d.pop("preset"))

        def _parse_remote(data: object) -> None | Registration | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                remote_type_0 = Registration.from_dict(data)

                return remote_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | Registration | Unset, data)

        remote = _parse_remote(d.pop("remote", UNSET))

        def _parse_created_at(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        created_at = _parse_created_at(d.pop("created_at", UNSET))

        env_info = cls(
            id=id,
            kind=kind,
            observation_space=observation_space,
            action_space=action_space,
            max_episode_steps=max_episode_steps,
            options=options,
            preset=preset,
            remote=remote,
            created_at=created_at,
        )

        env_info.additional_properties = d
        return env_info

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
