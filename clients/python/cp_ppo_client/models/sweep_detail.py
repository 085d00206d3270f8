from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.sweep_status import SweepStatus

if TYPE_CHECKING:
    from ..models.sweep_config import SweepConfig
    from ..models.sweep_progress import SweepProgress
    from ..models.sweep_spec import SweepSpec


T = TypeVar("T", bound="SweepDetail")


@_attrs_define
class SweepDetail:
    """A sweep with its configurations and their jobs.

    Attributes:
        id (int):
        name (str):
        status (SweepStatus): Where a sweep is: `queued` until one of its jobs starts, `running` until all have ended,
            then `succeeded` (every job did), `failed` (one failed) or `cancelled`.
        spec (SweepSpec): A sweep as it is posted.
        progress (SweepProgress): A sweep's jobs by status.
        cancel_requested (bool):
        created_at (str):
        configs (list[SweepConfig]):
    """

    id: int
    name: str
    status: SweepStatus
    spec: SweepSpec
    progress: SweepProgress
    cancel_requested: bool
    created_at: str
    configs: list[SweepConfig]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        id = self.id

        name = self.name

        status = self.status.value

        spec = self.spec.to_dict()

        progress = self.progress.to_dict()

        cancel_requested = self.cancel_requested

        created_at = self.created_at

        configs = []
        for configs_item_data in self.configs:
            configs_item = configs_item_data.to_dict()
            configs.append(configs_item)

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "id": id,
                "name": name,
                "status": status,
                "spec": spec,
                "progress": progress,
                "cancel_requested": cancel_requested,
                "created_at": created_at,
                "configs": configs,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.sweep_config import SweepConfig
        from ..models.sweep_progress import SweepProgress
        from ..models.sweep_spec import SweepSpec

        d = dict(src_dict)
        id = d.pop("id")

        name = d.pop("name")

        status = SweepStatus(d.pop("status"))

        spec = SweepSpec.from_dict(d.pop("spec"))

        progress = SweepProgress.from_dict(d.pop("progress"))

        cancel_requested = d.pop("cancel_requested")

        created_at = d.pop("created_at")

        configs = []
        _configs = d.pop("configs")
        for configs_item_data in _configs:
            configs_item = SweepConfig.from_dict(configs_item_data)

            configs.append(configs_item)

        sweep_detail = cls(
            id=id,
            name=name,
            status=status,
            spec=spec,
            progress=progress,
            cancel_requested=cancel_requested,
            created_at=created_at,
            configs=configs,
        )

        sweep_detail.additional_properties = d
        return sweep_detail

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
