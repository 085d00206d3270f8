from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="Prediction")


@_attrs_define
class Prediction:
    """The prediction for one state.

    Attributes:
        value (float): V(s).
        action (int | list[float]): The policy's deterministic action: argmax for a discrete env, the mean clipped to
            the action
            bounds for a continuous one.
        alpha (float): The miscoverage rate the quantile targets (coverage 1 - alpha).
        sigma (float | None | Unset): sigma(s); None for a run without an uncertainty head.
        lower (float | None | Unset): V(s) - q * sigma(s) (eq. 5); None without intervals or while q-hat is infinite.
        upper (float | None | Unset):
        probabilities (list[float] | None | Unset): The policy's probabilities of each action (discrete envs only).
        q_hat (float | None | Unset): The conformal quantile the interval was built with.
    """

    value: float
    action: int | list[float]
    alpha: float
    sigma: float | None | Unset = UNSET
    lower: float | None | Unset = UNSET
    upper: float | None | Unset = UNSET
    probabilities: list[float] | None | Unset = UNSET
    q_hat: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        value = self.value

        action: int | list[float]
        if isinstance(self.action, list):
            action = self.action

        else:
            action = self.action

        alpha = self.alpha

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

        probabilities: list[float] | None | Unset
        if isinstance(self.probabilities, Unset):
            probabilities = UNSET
        elif isinstance(self.probabilities, list):
            probabilities = self.probabilities

        else:
            probabilities = self.probabilities

        q_hat: float | None | Unset
        if isinstance(self.q_hat, Unset):
            q_hat = UNSET
        else:
            q_hat = self.q_hat

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "value": value,
                "action": action,
                "alpha": alpha,
            }
        )
        if sigma is not UNSET:
            field_dict["sigma"] = sigma
        if lower is not UNSET:
            field_dict["lower"] = lower
        if upper is not UNSET:
            field_dict["upper"] = upper
        if probabilities is not UNSET:
            field_dict["probabilities"] = probabilities
        if q_hat is not UNSET:
            field_dict["q_hat"] = q_hat

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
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

        alpha = d.pop("alpha")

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

        def _parse_probabilities(data: object) -> list[float] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                probabilities_type_0 = cast(list[float], data)

                return probabilities_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[float] | None | Unset, data)

        probabilities = _parse_probabilities(d.pop("probabilities", UNSET))

        def _parse_q_hat(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        q_hat = _parse_q_hat(d.pop("q_hat", UNSET))

        prediction = cls(
            value=value,
            action=action,
            alpha=alpha,
            sigma=sigma,
            lower=lower,
            upper=upper,
            probabilities=probabilities,
            q_hat=q_hat,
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
