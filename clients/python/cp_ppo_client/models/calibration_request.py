from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.certified_policy import CertifiedPolicy
from ..models.score_choice import ScoreChoice
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.groups import Groups


T = TypeVar("T", bound="CalibrationRequest")


@_attrs_define
class CalibrationRequest:
    """What to certify; every field is optional.

    Attributes:
        checkpoint (int | None | Unset): Checkpoint number; the job's latest when omitted.
        episodes (int | None | Unset): Calibration episodes M_cal, 1 to 100000 (default: the job's `certify_episodes`,
            or
            1000 when the job skipped its own certification).
        test_episodes (int | None | Unset): Test episodes M_test, 0 to 100000 (default: the job's
            `certify_test_episodes`).
        seed (int | None | Unset): Seed of the episodes (default: the job's seed).
        policy (CertifiedPolicy | None | Unset):
        groups (Groups | None | Unset):
        score (None | ScoreChoice | Unset):
    """

    checkpoint: int | None | Unset = UNSET
    episodes: int | None | Unset = UNSET
    test_episodes: int | None | Unset = UNSET
    seed: int | None | Unset = UNSET
    policy: CertifiedPolicy | None | Unset = UNSET
    groups: Groups | None | Unset = UNSET
    score: None | ScoreChoice | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        from ..models.groups import Groups

        checkpoint: int | None | Unset
        if isinstance(self.checkpoint, Unset):
            checkpoint = UNSET
        else:
            checkpoint = self.checkpoint

        episodes: int | None | Unset
        if isinstance(self.episodes, Unset):
            episodes = UNSET
        else:
            episodes = self.episodes

        test_episodes: int | None | Unset
        if isinstance(self.test_episodes, Unset):
            test_episodes = UNSET
        else:
            test_episodes = self.test_episodes

        seed: int | None | Unset
        if isinstance(self.seed, Unset):
            seed = UNSET
        else:
            seed = self.seed

        policy: None | str | Unset
        if isinstance(self.policy, Unset):
            policy = UNSET
        elif isinstance(self.policy, CertifiedPolicy):
            policy = self.policy.value
        else:
            policy = self.policy

        groups: dict[str, Any] | None | Unset
        if isinstance(self.groups, Unset):
            groups = UNSET
        elif isinstance(self.groups, Groups):
            groups = self.groups.to_dict()
        else:
            groups = self.groups

        score: None | str | Unset
        if isinstance(self.score, Unset):
            score = UNSET
        elif isinstance(self.score, ScoreChoice):
            score = self.score.value
        else:
            score = self.score

        field_dict: dict[str, Any] = {}

        field_dict.update({})
        if checkpoint is not UNSET:
            field_dict["checkpoint"] = checkpoint
        if episodes is not UNSET:
            field_dict["episodes"] = episodes
        if test_episodes is not UNSET:
            field_dict["test_episodes"] = test_episodes
        if seed is not UNSET:
            field_dict["seed"] = seed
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

        def _parse_checkpoint(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        checkpoint = _parse_checkpoint(d.pop("checkpoint", UNSET))

        def _parse_episodes(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        episodes = _parse_episodes(d.pop("episodes", UNSET))

        def _parse_test_episodes(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        test_episodes = _parse_test_episodes(d.pop("test_episodes", UNSET))

        def _parse_seed(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        seed = _parse_seed(d.pop("seed", UNSET))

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

        def _parse_score(data: object) -> None | ScoreChoice | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                score_type_0 = ScoreChoice(data)

                return score_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | ScoreChoice | Unset, data)

        score = _parse_score(d.pop("score", UNSET))

        calibration_request = cls(
            checkpoint=checkpoint,
            episodes=episodes,
            test_episodes=test_episodes,
            seed=seed,
            policy=policy,
            groups=groups,
            score=score,
        )

        return calibration_request
