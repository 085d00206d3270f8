from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.certified_policy import CertifiedPolicy
from ..types import UNSET, Unset

T = TypeVar("T", bound="PredictRequest")


@_attrs_define
class PredictRequest:
    """
    Attributes:
        states (list[list[float]]): Observations, each as long as the env's observation space.
        job_id (int | None | Unset): The job whose checkpoint answers; or `model`, not both.
        model (None | str | Unset): A named model (`POST /models`): `name` (its newest version), `name@alias` (e.g.
            `cartpole@champion`) or `name/3` (version 3); or `job_id`, not both.
        checkpoint (int | None | Unset): With `job_id`: the checkpoint number; the latest when omitted (so a running job
            serves
            its newest model). A model's version names its checkpoint itself.
        alpha (float | None | Unset): Miscoverage rate in (0, 1) of the intervals, served exactly from the checkpoint's
            certified calibration (a 422 when it has none); the job's alpha when omitted.
        alphas (list[float] | None | Unset): Several miscoverage rates at once (1 to 16, each in (0, 1)): every
            prediction then
            also has `intervals`, one per rate in this order, each served exactly from the
            certified calibration (a 422 without one). A rate below 1/(n + 1) gives an unbounded
            interval, said so, not an error.
        policy (CertifiedPolicy | None | Unset):
    """

    states: list[list[float]]
    job_id: int | None | Unset = UNSET
    model: None | str | Unset = UNSET
    checkpoint: int | None | Unset = UNSET
    alpha: float | None | Unset = UNSET
    alphas: list[float] | None | Unset = UNSET
    policy: CertifiedPolicy | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        states = []
        for states_item_data in self.states:
            states_item = states_item_data

            states.append(states_item)

        job_id: int | None | Unset
        if isinstance(self.job_id, Unset):
            job_id = UNSET
        else:
            job_id = self.job_id

        model: None | str | Unset
        if isinstance(self.model, Unset):
            model = UNSET
        else:
            model = self.model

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

        policy: None | str | Unset
        if isinstance(self.policy, Unset):
            policy = UNSET
        elif isinstance(self.policy, CertifiedPolicy):
            policy = self.policy.value
        else:
            policy = self.policy

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "states": states,
            }
        )
        if job_id is not UNSET:
            field_dict["job_id"] = job_id
        if model is not UNSET:
            field_dict["model"] = model
        if checkpoint is not UNSET:
            field_dict["checkpoint"] = checkpoint
        if alpha is not UNSET:
            field_dict["alpha"] = alpha
        if alphas is not UNSET:
            field_dict["alphas"] = alphas
        if policy is not UNSET:
            field_dict["policy"] = policy

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        states = []
        _states = d.pop("states")
        for states_item_data in _states:
            states_item = cast(list[float], states_item_data)

            states.append(states_item)

        def _parse_job_id(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        job_id = _parse_job_id(d.pop("job_id", UNSET))

        def _parse_model(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        model = _parse_model(d.pop("model", UNSET))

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

        def _parse_policy(data: object) -> CertifiedPolicy | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                policy_type_0 = CertifiedPolicy(data)

                return policy_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(CertifiedPolicy | None | Unset, data)

        policy = _parse_policy(d.pop("policy", UNSET))

        predict_request = cls(
            states=states,
            job_id=job_id,
            model=model,
            checkpoint=checkpoint,
            alpha=alpha,
            alphas=alphas,
            policy=policy,
        )

        return predict_request
