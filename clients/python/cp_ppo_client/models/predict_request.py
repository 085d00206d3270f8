from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..types import UNSET, Unset

T = TypeVar("T", bound="PredictRequest")


@_attrs_define
class PredictRequest:
    """
    Attributes:
        job_id (int):
        states (list[list[float]]): Observations, each as long as the env's observation space.
        checkpoint (int | None | Unset): Checkpoint number; the latest when omitted (so a running job serves its newest
            model).
        alpha (float | None | Unset): Miscoverage rate in (0, 1) of the intervals, served exactly from the checkpoint's
            certified calibration (a 422 when it has none); the job's alpha when omitted.
        alphas (list[float] | None | Unset): Several miscoverage rates at once (1 to 16, each in (0, 1)): every
            prediction then
            also has `intervals`, one per rate in this order, each served exactly from the
            certified calibration (a 422 without one). A rate below 1/(n + 1) gives an unbounded
            interval, said so, not an error.
    """

    job_id: int
    states: list[list[float]]
    checkpoint: int | None | Unset = UNSET
    alpha: float | None | Unset = UNSET
    alphas: list[float] | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        job_id = self.job_id

        states = []
        for states_item_data in self.states:
            states_item = states_item_data

            states.append(states_item)

        checkpoint: int | None | Unset
        if isinstance(self.checkpoint, Unset):
            checkpoint = UNSET
        else:
            checkpoint = self.checkpoint

        alpha: float | None | Unset
        if isinstance(self.alpha, Unset):
            alpha = UNSET
        else:
            alpha = self.alpha

        alphas: list[float] | None | Unset
        if isinstance(self.alphas, Unset):
            alphas = UNSET
        elif isinstance(self.alphas, list):
            alphas = self.alphas

        else:
            alphas = self.alphas

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "job_id": job_id,
                "states": states,
            }
        )
        if checkpoint is not UNSET:
            field_dict["checkpoint"] = checkpoint
        if alpha is not UNSET:
            field_dict["alpha"] = alpha
        if alphas is not UNSET:
            field_dict["alphas"] = alphas

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        job_id = d.pop("job_id")

        states = []
        _states = d.pop("states")
        for states_item_data in _states:
            states_item = cast(list[float], states_item_data)

            states.append(states_item)

        def _parse_checkpoint(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        checkpoint = _parse_checkpoint(d.pop("checkpoint", UNSET))

        def _parse_alpha(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        alpha = _parse_alpha(d.pop("alpha", UNSET))

        def _parse_alphas(data: object) -> list[float] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                alphas_type_0 = cast(list[float], data)

                return alphas_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[float] | None | Unset, data)

        alphas = _parse_alphas(d.pop("alphas", UNSET))

        predict_request = cls(
            job_id=job_id,
            states=states,
            checkpoint=checkpoint,
            alpha=alpha,
            alphas=alphas,
        )

        return predict_request
