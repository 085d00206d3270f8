from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.score_choice import ScoreChoice
from ..types import UNSET, Unset

T = TypeVar("T", bound="ScoreReport")


@_attrs_define
class ScoreReport:
    """The score an `auto` certification chose, and each score's median width on the test
    episodes, each calibrated on the same calibrating episodes.

        Attributes:
            chosen (ScoreChoice): What a certification request asks for.
            selection_episodes (int): Calibration episodes that selected (and then took no part in the calibration).
            sigma_width (float | None | Unset): Median width on the test states at alpha = 0.1 of each score: the served one
                is the
                narrower unless the selection split was misled.
            constant_width (float | None | Unset):
    """

    chosen: ScoreChoice
    selection_episodes: int
    sigma_width: float | None | Unset = UNSET
    constant_width: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        chosen = self.chosen.value

        selection_episodes = self.selection_episodes

        sigma_width: float | None | Unset
        if isinstance(self.sigma_width, Unset):
            sigma_width = UNSET
        else:
            sigma_width = self.sigma_width

        constant_width: float | None | Unset
        if isinstance(self.constant_width, Unset):
            constant_width = UNSET
        else:
            constant_width = self.constant_width

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "chosen": chosen,
                "selection_episodes": selection_episodes,
            }
        )
        if sigma_width is not UNSET:
            field_dict["sigma_width"] = sigma_width
        if constant_width is not UNSET:
            field_dict["constant_width"] = constant_width

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        chosen = ScoreChoice(d.pop("chosen"))

        selection_episodes = d.pop("selection_episodes")

        def _parse_sigma_width(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        sigma_width = _parse_sigma_width(d.pop("sigma_width", UNSET))

        def _parse_constant_width(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        constant_width = _parse_constant_width(d.pop("constant_width", UNSET))

        score_report = cls(
            chosen=chosen,
            selection_episodes=selection_episodes,
            sigma_width=sigma_width,
            constant_width=constant_width,
        )

        score_report.additional_properties = d
        return score_report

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
