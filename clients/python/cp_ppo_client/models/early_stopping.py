from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..types import UNSET, Unset

T = TypeVar("T", bound="EarlyStopping")


@_attrs_define
class EarlyStopping:
    """Successive halving: at each rung, once every configuration still running has every seed's
    run at that point of its training (or ended), the configurations are ranked by the mean over
    seeds of their evaluation reward there, and only the best `keep` of them go on; the others'
    jobs are cancelled. A run's reward at a rung is its first evaluation at or after the rung's
    step, so the decision depends on the runs alone, never on which job ran first: the same
    sweep stops the same configurations on any number of workers.

        Attributes:
            rungs (list[float]): Where the configurations are compared, as fractions of each job's `total_steps`:
                increasing, each in (0, 1).
            keep (float | Unset): The fraction of the configurations still running that each rung keeps, rounded up (at
                least one); 0.5 halves them.
    """

    rungs: list[float]
    keep: float | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        rungs = self.rungs

        keep = self.keep

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "rungs": rungs,
            }
        )
        if keep is not UNSET:
            field_dict["keep"] = keep

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        rungs = cast(list[float], d.pop("rungs"))

        keep = d.pop("keep", UNSET)

        early_stopping = cls(
            rungs=rungs,
            keep=keep,
        )

        return early_stopping
