from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.certified_policy import CertifiedPolicy
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.calibration_used import CalibrationUsed
    from ..models.model_served import ModelServed
    from ..models.prediction import Prediction


T = TypeVar("T", bound="PredictResponse")


@_attrs_define
class PredictResponse:
    """
    Attributes:
        job_id (int): The job whose checkpoint answered.
        policy (CertifiedPolicy): Which policy a certification plays, and so what its interval is for: G(s) when the
            episode
            continues from s under that policy.
        checkpoint (int): The checkpoint that answered.
        calibration (CalibrationUsed): The calibration behind a response's intervals.
        predictions (list[Prediction]): One prediction per posted state, in order.
        model (ModelServed | None | Unset):
        levels (list[CalibrationUsed] | None | Unset): With `alphas`: the certified level of each (its q-hat, None when
            unbounded, and its
            test coverage), in their order.
    """

    job_id: int
    policy: CertifiedPolicy
    checkpoint: int
    calibration: CalibrationUsed
    predictions: list[Prediction]
    model: ModelServed | None | Unset = UNSET
    levels: list[CalibrationUsed] | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.model_served import ModelServed

        job_id = self.job_id

        policy = self.policy.value

        checkpoint = self.checkpoint

        calibration = self.calibration.to_dict()

        predictions = []
        for predictions_item_data in self.predictions:
            predictions_item = predictions_item_data.to_dict()
            predictions.append(predictions_item)

        model: dict[str, Any] | None | Unset
        if isinstance(self.model, Unset):
            model = UNSET
        elif isinstance(self.model, ModelServed):
            model = self.model.to_dict()
        else:
            model = self.model

        levels: list[dict[str, Any]] | None | Unset
        if isinstance(self.levels, Unset):
            levels = UNSET
        elif isinstance(self.levels, list):
            levels = []
            for levels_type_0_item_data in self.levels:
                levels_type_0_item = levels_type_0_item_data.to_dict()
                levels.append(levels_type_0_item)

        else:
            levels = self.levels

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "job_id": job_id,
                "policy": policy,
                "checkpoint": checkpoint,
                "calibration": calibration,
                "predictions": predictions,
            }
        )
        if model is not UNSET:
            field_dict["model"] = model
        if levels is not UNSET:
            field_dict["levels"] = levels

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.calibration_used import CalibrationUsed
        from ..models.model_served import ModelServed
        from ..models.prediction import Prediction

        d = dict(src_dict)
        job_id = d.pop("job_id")

        policy = CertifiedPolicy(d.pop("policy"))

        checkpoint = d.pop("checkpoint")

        calibration = CalibrationUsed.from_dict(d.pop("calibration"))

        predictions = []
        _predictions = d.pop("predictions")
        for predictions_item_data in _predictions:
            predictions_item = Prediction.from_dict(predictions_item_data)

            predictions.append(predictions_item)

        def _parse_model(data: object) -> ModelServed | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                model_type_0 = ModelServed.from_dict(data)

                return model_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(ModelServed | None | Unset, data)

        model = _parse_model(d.pop("model", UNSET))

        def _parse_levels(data: object) -> list[CalibrationUsed] | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, list):
                    raise TypeError()
                levels_type_0 = []
                _levels_type_0 = data
                for levels_type_0_item_data in _levels_type_0:
                    levels_type_0_item = CalibrationUsed.from_dict(
                        levels_type_0_item_data
                    )

                    levels_type_0.append(levels_type_0_item)

                return levels_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(list[CalibrationUsed] | None | Unset, data)

        levels = _parse_levels(d.pop("levels", UNSET))

        predict_response = cls(
            job_id=job_id,
            policy=policy,
            checkpoint=checkpoint,
            calibration=calibration,
            predictions=predictions,
            model=model,
            levels=levels,
        )

        predict_response.additional_properties = d
        return predict_response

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
