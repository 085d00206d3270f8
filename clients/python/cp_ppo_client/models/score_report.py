from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.score_choice import ScoreChoice
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.interval_scale_type_0 import IntervalScaleType0
    from ..models.interval_scale_type_1 import IntervalScaleType1
    from ..models.interval_scale_type_2 import IntervalScaleType2


T = TypeVar("T", bound="ScoreReport")


@_attrs_define
class ScoreReport:
    """What a `refit` or `auto` certification chose and fitted, and each score's median width on
    the test episodes, each calibrated on the same calibrating episodes.

        Attributes:
            chosen (ScoreChoice): What a certification request asks for.
            selection_episodes (int): Calibration episodes that fitted and selected (and then took no part in the
                calibration).
            scale (IntervalScaleType0 | IntervalScaleType1 | IntervalScaleType2 | None | Unset):
            sigma_width (float | None | Unset): Median width on the test states at alpha = 0.1 of each score: the served one
                is the
                narrowest unless the selection split was misled.
            constant_width (float | None | Unset):
            refit_width (float | None | Unset):
    """

    chosen: ScoreChoice
    selection_episodes: int
    scale: (
        IntervalScaleType0 | IntervalScaleType1 | IntervalScaleType2 | None | Unset
    ) = UNSET
    sigma_width: float | None | Unset = UNSET
    constant_width: float | None | Unset = UNSET
    refit_width: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.interval_scale_type_0 import IntervalScaleType0
        from ..models.interval_scale_type_1 import IntervalScaleType1
        from ..models.interval_scale_type_2 import IntervalScaleType2

        chosen = self.chosen.value

        selection_episodes = self.selection_episodes

        scale: dict[str, Any] | None | Unset
        if isinstance(self.scale, Unset):
            scale = UNSET
        elif (
            isinstance(self.scale, IntervalScaleType0)
            or isinstance(self.scale, IntervalScaleType1)
            or isinstance(self.scale, IntervalScaleType2)
        ):
            scale = self.scale.to_dict()
        else:
            scale = self.scale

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

        refit_width: float | None | Unset
        if isinstance(self.refit_width, Unset):
            refit_width = UNSET
        else:
            refit_width = self.refit_width

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "chosen": chosen,
                "selection_episodes": selection_episodes,
            }
        )
        if scale is not UNSET:
            field_dict["scale"] = scale
        if sigma_width is not UNSET:
            field_dict["sigma_width"] = sigma_width
        if constant_width is not UNSET:
            field_dict["constant_width"] = constant_width
        if refit_width is not UNSET:
            field_dict["refit_width"] = refit_width

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.interval_scale_type_0 import IntervalScaleType0
        from ..models.interval_scale_type_1 import IntervalScaleType1
        from ..models.interval_scale_type_2 import IntervalScaleType2

        d = dict(src_dict)
        chosen = ScoreChoice(d.pop("chosen"))

        selection_episodes = d.pop("selection_episodes")

        def _parse_scale(
            data: object,
        ) -> (
            IntervalScaleType0 | IntervalScaleType1 | IntervalScaleType2 | None | Unset
        ):
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                componentsschemas_interval_scale_type_0 = IntervalScaleType0.from_dict(
                    data
                )

                return componentsschemas_interval_scale_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                componentsschemas_interval_scale_type_1 = IntervalScaleType1.from_dict(
                    data
                )

                return componentsschemas_interval_scale_type_1
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                componentsschemas_interval_scale_type_2 = IntervalScaleType2.from_dict(
                    data
                )

                return componentsschemas_interval_scale_type_2
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(
                IntervalScaleType0
                | IntervalScaleType1
                | IntervalScaleType2
                | None
                | Unset,
                data,
            )

        scale = _parse_scale(d.pop("scale", UNSET))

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

        def _parse_refit_width(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        refit_width = _parse_refit_width(d.pop("refit_width", UNSET))

        score_report = cls(
            chosen=chosen,
            selection_episodes=selection_episodes,
            scale=scale,
            sigma_width=sigma_width,
            constant_width=constant_width,
            refit_width=refit_width,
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
