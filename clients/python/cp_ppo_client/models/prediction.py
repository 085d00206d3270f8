from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.level_interval import LevelInterval
    from ..models.policy_distribution_type_0 import PolicyDistributionType0
    from ..models.policy_distribution_type_1 import PolicyDistributionType1


T = TypeVar("T", bound="Prediction")


@_attrs_define
class Prediction:
    """The prediction for one state.

    Attributes:
        value (float): V(s).
        action (int | list[float]): The policy's deterministic action: argmax for a discrete env, the mean clipped to
            the action
            bounds for a continuous one.
        distribution (PolicyDistributionType0 | PolicyDistributionType1): The action distribution of the policy at a
            state.
        sigma (float | None | Unset): sigma(s); None for a run without an uncertainty head (its intervals take sigma =
            1).
        lower (float | None | Unset): V(s) - q * sigma(s) (eq. 5), the interval's lower end for G(s), the discounted
            return-to-go under the policy in `distribution`; None without a (finite) q-hat.
        upper (float | None | Unset): V(s) + q * sigma(s).
        intervals (list[LevelInterval] | None | Unset): The intervals at each of the levels asked for at once
            (`alphas`), in their order.
        prediction_id (None | str | Unset): With a certified interval: the id to post the realized return G(s) under
            (`POST /predictions/feedback`), which monitors the certification in use.
        group (int | None | Unset): With a Mondrian certification: the state's group, whose own q-hat built its
            intervals (`calibration.groups`).
    """

    value: float
    action: int | list[float]
    distribution: PolicyDistributionType0 | PolicyDistributionType1
    sigma: float | None | Unset = UNSET
    lower: float | None | Unset = UNSET
    upper: float | None | Unset = UNSET
    intervals: list[LevelInterval] | None | Unset = UNSET
    prediction_id: None | str | Unset = UNSET
    group: int | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.policy_distribution_type_0 import PolicyDistributionType0

        value = self.value

        action: int | list[float]
        if isinstance(self.action, list):
            action = self.action

        else:
            action = self.action

        distribution: dict[str, Any]
        if isinstance(self.distribution, PolicyDistributionType0):
            distribution = self.distribution.to_dict()
        else:
            distribution = self.distribution.to_dict()

        sigma: float | None | Unset
        if isinstance(self.sigma, Unset):
            sigma = UNSET
        else:
            sigma = self.sigma

        lower: float | None | Unset
        if isinstance(self.lower, Unset):
            lower = UNSET
        else:
            lower = self.lower

        upper: float | None | Unset
        if isinstance(self.upper, Unset):
            upper = UNSET
        else:
            upper = self.upper

        intervals: list[dict[str, Any]] | None | Unset
        if isinstance(self.intervals, Unset):
            intervals = UNSET
        elif isinstance(self.intervals, list):
            intervals = []
            for intervals_type_0_item_data in self.intervals:
                intervals_type_0_item = intervals_type_0_item_data.to_dict()
                intervals.append(intervals_type_0_item)

        else:
            intervals = self.intervals

        prediction_id: None | str | Unset
        if isinstance(self.prediction_id, Unset):
            prediction_id = UNSET
        else:
            prediction_id = self.prediction_id

        group: int | None | Unset
        if isinstance(self.group, Unset):
            group = UNSET
        else:
            group = self.group

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "value": value,
                "action": action,
                "distribution": distribution,
            }
        )
        if sigma is not UNSET:
            field_dict["sigma"] = sigma
        if lower is not UNSET:
            field_dict["lower"] = lower
        if upper is not UNSET:
            field_dict["upper"] = upper
        if intervals is not UNSET:
            field_dict["intervals"] = intervals
        if prediction_id is not UNSET:
            field_dict["prediction_id"] = prediction_id
        if group is not UNSET:
            field_dict["group"] = group

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.level_interval import LevelInterval
        from ..models.policy_distribution_type_0 import PolicyDistributionType0
        from ..models.policy_distribution_type_1 import PolicyDistributionType1

        d = dict(src_dict)
        value = d.pop("value")

        def _parse_action(data: object) -> int | list[float]:
            try:
                if not isinstance(data, list):
                    raise TypeError()
                componentsschemas_predicted_action_type_1 = cast(list[float], data)

                return componentsschemas_predicted_action_type_1
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(int | list[float], data)

        action = _parse_action(d.pop("action"))

        def _parse_distribution(
            data: object,
        ) -> PolicyDistributionType0 | PolicyDistributionType1:
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                componentsschemas_policy_distribution_type_0 = (
                    PolicyDistributionType0.from_dict(data)
                )

                return componentsschemas_policy_distribution_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            if not isinstance(data, dict):
                raise TypeError()
            componentsschemas_policy_distribution_type_1 = (
                PolicyDistributionType1.from_dict(data)
            )

            return componentsschemas_policy_distribution_type_1

        distribution = _parse_distribution(d.pop("distribution"))

        def _parse_sigma(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        sigma = _parse_sigma(d.pop("sigma", UNSET))

        def _parse_lower(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        lower = _parse_lower(d.pop("lower", UNSET))

        def _parse_upper(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        upper = _parse_upper(d.pop("upper", UNSET))

        def _parse_intervals(data: object) -> list[LevelInterval] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                intervals_type_0 = []
                _intervals_type_0 = data
                for intervals_type_0_item_data in _intervals_type_0:
                    intervals_type_0_item = LevelInterval.from_dict(
                        intervals_type_0_item_data
                    )

                    intervals_type_0.append(intervals_type_0_item)

                return intervals_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[LevelInterval] | None | Unset, data)

        intervals = _parse_intervals(d.pop("intervals", UNSET))

        def _parse_prediction_id(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        prediction_id = _parse_prediction_id(d.pop("prediction_id", UNSET))

        def _parse_group(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        group = _parse_group(d.pop("group", UNSET))

        prediction = cls(
            value=value,
            action=action,
            distribution=distribution,
            sigma=sigma,
            lower=lower,
            upper=upper,
            intervals=intervals,
            prediction_id=prediction_id,
            group=group,
        )

        prediction.additional_properties = d
        return prediction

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
