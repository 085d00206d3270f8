from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define

T = TypeVar("T", bound="FeedbackItem")


@_attrs_define
class FeedbackItem:
    """
    Attributes:
        prediction_id (str): A prediction's `prediction_id` (given with certified intervals).
        realized_return (float): The discounted return-to-go G(s) realized from the predicted state, under the policy
            the
            interval is for, as the certification measures it (continued past the time limit).
    """

    prediction_id: str
    realized_return: float

    def to_dict(self) -> dict[str, Any]:
        prediction_id = self.prediction_id

        realized_return = self.realized_return

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "prediction_id": prediction_id,
                "realized_return": realized_return,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        prediction_id = d.pop("prediction_id")

        realized_return = d.pop("realized_return")

        feedback_item = cls(
            prediction_id=prediction_id,
            realized_return=realized_return,
        )

        return feedback_item
