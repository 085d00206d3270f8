from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.env_info_action_space import EnvInfoActionSpace
    from ..models.env_info_observation_space import EnvInfoObservationSpace
    from ..models.env_info_options import EnvInfoOptions
    from ..models.train_config import TrainConfig


T = TypeVar("T", bound="EnvInfo")


@_attrs_define
class EnvInfo:
    """
    Attributes:
        id (str):
        observation_space (EnvInfoObservationSpace):
        action_space (EnvInfoActionSpace):
        max_episode_steps (int):
        options (EnvInfoOptions): The options a job's `env_options` may set, with Gymnasium's defaults (empty when
            `gymnasium.make` takes none).
        preset (TrainConfig): A complete, validated training configuration. Names follow Stable-Baselines3.
    """

    id: str
    observation_space: EnvInfoObservationSpace
    action_space: EnvInfoActionSpace
    max_episode_steps: int
    options: EnvInfoOptions
    preset: TrainConfig
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        id = self.id

        observation_space = self.observation_space.to_dict()

        action_space = self.action_space.to_dict()

        max_episode_steps = self.max_episode_steps

        options = self.options.to_dict()

        preset = self.preset.to_dict()

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "id": id,
                "observation_space": observation_space,
                "action_space": action_space,
                "max_episode_steps": max_episode_steps,
                "options": options,
                "preset": preset,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.env_info_action_space import EnvInfoActionSpace
        from ..models.env_info_observation_space import EnvInfoObservationSpace
        from ..models.env_info_options import EnvInfoOptions
        from ..models.train_config import TrainConfig

        d = dict(src_dict)
        id = d.pop("id")

        observation_space = EnvInfoObservationSpace.from_dict(
            d.pop("observation_space")
        )

        action_space = EnvInfoActionSpace.from_dict(d.pop("action_space"))

        max_episode_steps = d.pop("max_episode_steps")

        options = EnvInfoOptions.from_dict(d.pop("options"))

        preset = TrainConfig.from_dict(d.pop("preset"))

        env_info = cls(
            id=id,
            observation_space=observation_space,
            action_space=action_space,
            max_episode_steps=max_episode_steps,
            options=options,
            preset=preset,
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
