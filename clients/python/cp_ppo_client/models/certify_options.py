from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.certified_policy import CertifiedPolicy
from ..types import UNSET, Unset

T = TypeVar("T", bound="CertifyOptions")


@_attrs_define
class CertifyOptions:
    """How many episodes to run, from which seed, and under which policy.

    Attributes:
        episodes (int): Calibration episodes M_cal (one state each).
        test_episodes (int): Held-out test episodes M_test that measure the coverage.
        seed (int): Seeds every episode's env reset and action draws; any seed, independent of training's.
        policy (CertifiedPolicy | Unset): Which policy a certification plays, and so what its interval is for: G(s) when
            the episode
            continues from s under that policy.
    """

    episodes: int
    test_episodes: int
    seed: int
    policy: CertifiedPolicy | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        episodes = self.episodes

        test_episodes = self.test_episodes

        seed = self.seed

        policy: str | Unset = UNSET
        if not isinstance(self.policy, Unset):
            policy = self.policy.value

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "episodes": episodes,
                "test_episodes": test_episodes,
                "seed": seed,
            }
        )
        if policy is not UNSET:
            field_dict["policy"] = policy

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        episodes = d.pop("episodes")

        test_episodes = d.pop("test_episodes")

        seed = d.pop("seed")

        _policy = d.pop("policy", UNSET)
        policy: CertifiedPolicy | Unset
        if isinstance(_policy, Unset):
            policy = UNSET
        else:
            policy = CertifiedPolicy(_policy)

        certify_options = cls(
            episodes=episodes,
            test_episodes=test_episodes,
            seed=seed,
            policy=policy,
        )

        certify_options.additional_properties = d
        return certify_options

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
