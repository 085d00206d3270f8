from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="CheckpointInfo")


@_attrs_define
class CheckpointInfo:
    """A checkpoint's metadata (the blob is fetched separately).

    Attributes:
        n (int): 1, 2, ... in the order the checkpoints were taken.
        step (int):
        created_at (str):
        size_bytes (int):
        eval_reward (float | None | Unset):
    """

    n: int
    step: int
    created_at: str
    size_bytes: int
    eval_reward: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        n = self.n

        step = self.step

        created_at = self.created_at

        size_bytes = self.size_bytes

        eval_reward: float | None | Unset
        if isinstance(self.eval_reward, Unset):
            eval_reward = UNSET
        else:
            eval_reward = self.eval_reward

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "n": n,
                "step": step,
                "created_at": created_at,
                "size_bytes": size_bytes,
            }
        )
        if eval_reward is not UNSET:
            field_dict["eval_reward"] = eval_reward

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        n = d.pop("n")

        step = d.pop("step")

        created_at = d.pop("created_at")

        size_bytes = d.pop("size_bytes")

        def _parse_eval_reward(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        eval_reward = _parse_eval_reward(d.pop("eval_reward", UNSET))

        checkpoint_info = cls(
            n=n,
            step=step,
            created_at=created_at,
            size_bytes=size_bytes,
            eval_reward=eval_reward,
        )

        checkpoint_info.additional_properties = d
        return checkpoint_info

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
