from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.calibration_used import CalibrationUsed
    from ..models.prediction import Prediction


T = TypeVar("T", bound="PredictResponse")


@_attrs_define
class PredictResponse:
    """
    Attributes:
        job_id (int):
        checkpoint (int): The checkpoint that answered.
        calibration (CalibrationUsed): The calibration behind a response's intervals.
        predictions (list[Prediction]): One prediction per posted state, in order.
    """

    job_id: int
    checkpoint: int
    calibration: CalibrationUsed
    predictions: list[Prediction]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        job_id = self.job_id

        checkpoint = self.checkpoint

        calibration = self.calibration.to_dict()

        predictions = []
        for predictions_item_data in self.predictions:
            predictions_item = predictions_item_data.to_dict()
            predictions.append(predictions_item)

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "job_id": job_id,
                "checkpoint": checkpoint,
                "calibration": calibration,
                "predictions": predictions,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.calibration_used import CalibrationUsed
        from ..models.prediction import Prediction

        d = dict(src_dict)
        job_id = d.pop("job_id")

        checkpoint = d.pop("checkpoint")

        calibration = CalibrationUsed.from_dict(d.pop("calibration"))

        predictions = []
        _predictions = d.pop("predictions")
        for predictions_item_data in _predictions:
            predictions_item = Prediction.from_dict(predictions_item_data)

            predictions.append(predictions_item)

        predict_response = cls(
            job_id=job_id,
            checkpoint=checkpoint,
            calibration=calibration,
            predictions=predictions,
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
