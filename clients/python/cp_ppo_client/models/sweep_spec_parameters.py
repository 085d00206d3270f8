from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.parameter_type_0 import ParameterType0
    from ..models.parameter_type_1 import ParameterType1


T = TypeVar("T", bound="SweepSpecParameters")


@_attrs_define
class SweepSpecParameters:
    """The fields to vary, each by a list of values or a range, by name of the job body's
    fields (`algorithm`, `learning_rate`, `n_cal`...).

    """

    additional_properties: dict[str, ParameterType0 | ParameterType1] = _attrs_field(
        init=False, factory=dict
    )

    def to_dict(self) -> dict[str, Any]:
        from ..models.parameter_type_0 import ParameterType0

        field_dict: dict[str, Any] = {}
        for prop_name, prop in self.additional_properties.items():
            if isinstance(prop, ParameterType0):
                field_dict[prop_name] = prop.to_dict()
            else:
                field_dict[prop_name] = prop.to_dict()

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.parameter_type_0 import ParameterType0
        from ..models.parameter_type_1 import ParameterType1

        d = dict(src_dict)
        sweep_spec_parameters = cls()

        additional_properties = {}
        for prop_name, prop_dict in d.items():

            def _parse_additional_property(
                data: object,
            ) -> ParameterType0 | ParameterType1:
                try:
                    if not isinstance(data, dict):
                        raise TypeError()
                    componentsschemas_parameter_type_0 = ParameterType0.from_dict(data)

                    return componentsschemas_parameter_type_0
                except (TypeError, ValueError, AttributeError, KeyError):
                    pass
                if not isinstance(data, dict):
                    raise TypeError()
                componentsschemas_parameter_type_1 = ParameterType1.from_dict(data)

                return componentsschemas_parameter_type_1

            additional_property = _parse_additional_property(prop_dict)

            additional_properties[prop_name] = additional_property

        sweep_spec_parameters.additional_properties = additional_properties
        return sweep_spec_parameters

    @property
    def additional_keys(self) -> list[str]:
        return list(self.additional_properties.keys())

    def __getitem__(self, key: str) -> ParameterType0 | ParameterType1:
        return self.additional_properties[key]

    def __setitem__(self, key: str, value: ParameterType0 | ParameterType1) -> None:
        self.additional_properties[key] = value

    def __delitem__(self, key: str) -> None:
        del self.additional_properties[key]

    def __contains__(self, key: str) -> bool:
        return key in self.additional_properties
