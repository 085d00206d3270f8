from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.certified_policy import CertifiedPolicy
from ..models.score_choice import ScoreChoice
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.groups import Groups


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
        groups (Groups | None | Unset):
        score (ScoreChoice | Unset): What a certification request asks for.
    """

    episodes: int
    test_episodes: int
    seed: int
    policy: CertifiedPolicy | Unset = UNSET
    groups: Groups | None | Unset = UNSET
    score: ScoreChoice | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.groups import Groups

        episodes = self.episodes

        test_episodes = self.test_episodes

        seed = self.seed

        policy: str | Unset = UNSET
        if not isinstance(self.policy, Unset):
            policy = self.policy.value

        groups: dict[str, Any] | None | Unset
        if isinstance(self.groups, Unset):
            groups = UNSET
        elif isinstance(self.groups, Groups):
            groups = self.groups.to_dict()
        else:
            groups = self.groups

        score: str | Unset = UNSET
        if not isinstance(self.score, Unset):
            score = self.score.value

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
        if groups is not UNSET:
            field_dict["groups"] = groups
        if score is not UNSET:
            field_dict["score"] = score

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.groups import Groups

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

        def _parse_groups(data: object) -> Groups | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                groups_type_0 = Groups.from_dict(data)

                return groups_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(Groups | None | Unset, data)

        groups = _parse_groups(d.pop("groups", UNSET))

        _score = d.pop("score", UNSET)
        score: ScoreChoice | Unset
        if isinstance(_score, Unset):
            score = UNSET
        else:
            score = ScoreChoice(_score)

        certify_options = cls(
            episodes=episodes,
            test_episodes=test_episodes,
            seed=seed,
            policy=policy,
            groups=groups,
            score=score,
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
