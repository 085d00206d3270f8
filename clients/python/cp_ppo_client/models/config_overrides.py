from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.algorithm import Algorithm
from ..models.backend_kind import BackendKind
from ..models.calibration import Calibration
from ..models.calibration_set import CalibrationSet
from ..models.eval_seeds import EvalSeeds
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.config_overrides_env_options_type_0 import (
        ConfigOverridesEnvOptionsType0,
    )


T = TypeVar("T", bound="ConfigOverrides")


@_attrs_define
class ConfigOverrides:
    """Every field of [`TrainConfig`] as optional: what a user posts or types. A field not
    given takes the preset of the env and algorithm.

        Attributes:
            env (None | str | Unset):
            env_options (ConfigOverridesEnvOptionsType0 | None | Unset): Keyword arguments of `gymnasium.make(env,
                **env_options)`, e.g. `{"continuous": true}` for
                LunarLander-v3; empty for Gymnasium's defaults.
            algorithm (Algorithm | None | Unset):
            seed (int | None | Unset):
            total_steps (int | None | Unset):
            learning_rate (float | None | Unset):
            gamma (float | None | Unset):
            gae_lambda (float | None | Unset):
            clip_range (float | None | Unset):
            vf_coef (float | None | Unset):
            ent_coef (float | None | Unset):
            n_epochs (int | None | Unset):
            batch_size (int | None | Unset):
            hidden_dim (int | None | Unset):
            n_envs (int | None | Unset):
            n_steps (int | None | Unset):
            max_grad_norm (float | None | Unset):
            normalize_advantage (bool | None | Unset):
            alpha (float | None | Unset): Miscoverage rate: the intervals target 1 - alpha coverage.
            lambda_ (float | None | Unset): lambda of eq. 6: the scale of the adaptive entropy bonus.
            n_cal (int | None | Unset):
            n_min (int | None | Unset):
            n_update (int | None | Unset):
            calibration (Calibration | None | Unset):
            calibration_set (CalibrationSet | None | Unset):
            aci_eta (float | None | Unset): ACI's step size eta, per tuple; used only with `calibration = "aci"`.
            tracking_lr (float | None | Unset): Quantile tracking's step of ln q, per tuple; used only with
                `calibration = "quantile_tracking"`.
            tracked_window_eta (float | None | Unset): The tracked window's step of ln c per unit of a rollout's
                miscoverage; used only with
                `calibration = "tracked_window"`.
            aci_rollout_eta (float | None | Unset): The per-rollout ACI's step of the level per rollout; used only with
                `calibration = "aci_per_rollout"`.
            tracking_rollout_lr (float | None | Unset): The per-rollout quantile tracking's step of ln q per unit of a
                rollout's miscoverage; used
                only with `calibration = "quantile_tracking_per_rollout"`.
            compare_calibrations (bool | None | Unset): Also score every other calibration (method and set) on this run's
                stream, reported side by
                side in the summary's `calibrations`. The training is the same: the others only watch.
            uncertainty_head (bool | None | Unset):
            conformal (bool | None | Unset):
            adaptive_entropy (bool | None | Unset):
            detach_uncertainty (bool | None | Unset): The uncertainty head reads the critic's features detached: L_UNC
                trains the head only.
            n_evaluations (int | None | Unset): Number of evaluations over the run: one every floor(total_steps /
                n_evaluations) steps.
            eval_episodes (int | None | Unset):
            eval_seeds (EvalSeeds | None | Unset):
            backend (BackendKind | None | Unset):
            certify_episodes (int | None | Unset): Calibration episodes M_cal run with the frozen final checkpoint before a
                service job
                succeeds; 0 skips the certification (then `/predict` serves the training window's q-hat).
                The preset's: 1000, or 500 on CartPole-v1, 200 on LunarLander-v3 and 300 on
                BipedalWalker-v3.
            certify_test_episodes (int | None | Unset): Held-out episodes M_test that measure the certified coverage. The
                preset's: 500, or
                250 on CartPole-v1, 100 on LunarLander-v3 and 150 on BipedalWalker-v3.
            certify_greedy (bool | None | Unset): Also certify the greedy policy (the deterministic action `/predict`
                returns) after the
                sampled one, with the same episode counts, before the job succeeds: twice the
                certification's time. The preset's: on for Pendulum-v1 and Acrobot-v1, where both fit
                in a quarter of the training, off elsewhere (`POST /jobs/{id}/calibrations` with
                `policy: greedy` certifies it later). A config stored before it existed reads as off.
    """

    env: None | str | Unset = UNSET
    env_options: ConfigOverridesEnvOptionsType0 | None | Unset = UNSET
    algorithm: Algorithm | None | Unset = UNSET
    seed: int | None | Unset = UNSET
    total_steps: int | None | Unset = UNSET
    learning_rate: float | None | Unset = UNSET
    gamma: float | None | Unset = UNSET
    gae_lambda: float | None | Unset = UNSET
    clip_range: float | None | Unset = UNSET
    vf_coef: float | None | Unset = UNSET
    ent_coef: float | None | Unset = UNSET
    n_epochs: int | None | Unset = UNSET
    batch_size: int | None | Unset = UNSET
    hidden_dim: int | None | Unset = UNSET
    n_envs: int | None | Unset = UNSET
    n_steps: int | None | Unset = UNSET
    max_grad_norm: float | None | Unset = UNSET
    normalize_advantage: bool | None | Unset = UNSET
    alpha: float | None | Unset = UNSET
    lambda_: float | None | Unset = UNSET
    n_cal: int | None | Unset = UNSET
    n_min: int | None | Unset = UNSET
    n_update: int | None | Unset = UNSET
    calibration: Calibration | None | Unset = UNSET
    calibration_set: CalibrationSet | None | Unset = UNSET
    aci_eta: float | None | Unset = UNSET
    tracking_lr: float | None | Unset = UNSET
    tracked_window_eta: float | None | Unset = UNSET
    aci_rollout_eta: float | None | Unset = UNSET
    tracking_rollout_lr: float | None | Unset = UNSET
    compare_calibrations: bool | None | Unset = UNSET
    uncertainty_head: bool | None | Unset = UNSET
    conformal: bool | None | Unset = UNSET
    adaptive_entropy: bool | None | Unset = UNSET
    detach_uncertainty: bool | None | Unset = UNSET
    n_evaluations: int | None | Unset = UNSET
    eval_episodes: int | None | Unset = UNSET
    eval_seeds: EvalSeeds | None | Unset = UNSET
    backend: BackendKind | None | Unset = UNSET
    certify_episodes: int | None | Unset = UNSET
    certify_test_episodes: int | None | Unset = UNSET
    certify_greedy: bool | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        from ..models.config_overrides_env_options_type_0 import (
            ConfigOverridesEnvOptionsType0,
        )

        env: None | str | Unset
        if isinstance(self.env, Unset):
            env = UNSET
        else:
            env = self.env

        env_options: dict[str, Any] | None | Unset
        if isinstance(self.env_options, Unset):
            env_options = UNSET
        elif isinstance(self.env_options, ConfigOverridesEnvOptionsType0):
            env_options = self.env_options.to_dict()
        else:
            env_options = self.env_options

        algorithm: None | str | Unset
        if isinstance(self.algorithm, Unset):
            algorithm = UNSET
        elif isinstance(self.algorithm, Algorithm):
            algorithm = self.algorithm.value
        else:
            algorithm = self.algorithm

        seed: int | None | Unset
        if isinstance(self.seed, Unset):
            seed = UNSET
        else:
            seed = self.seed

        total_steps: int | None | Unset
        if isinstance(self.total_steps, Unset):
            total_steps = UNSET
        else:
            total_steps = self.total_steps

        learning_rate: float | None | Unset
        if isinstance(self.learning_rate, Unset):
            learning_rate = UNSET
        else:
            learning_rate = self.learning_rate

        gamma: float | None | Unset
        if isinstance(self.gamma, Unset):
            gamma = UNSET
        else:
            gamma = self.gamma

        gae_lambda: float | None | Unset
        if isinstance(self.gae_lambda, Unset):
            gae_lambda = UNSET
        else:
            gae_lambda = self.gae_lambda

        clip_range: float | None | Unset
        if isinstance(self.clip_range, Unset):
            clip_range = UNSET
        else:
            clip_range = self.clip_range

        vf_coef: float | None | Unset
        if isinstance(self.vf_coef, Unset):
            vf_coef = UNSET
        else:
            vf_coef = self.vf_coef

        ent_coef: float | None | Unset
        if isinstance(self.ent_coef, Unset):
            ent_coef = UNSET
        else:
            ent_coef = self.ent_coef

        n_epochs: int | None | Unset
        if isinstance(self.n_epochs, Unset):
            n_epochs = UNSET
        else:
            n_epochs = self.n_epochs

        batch_size: int | None | Unset
        if isinstance(self.batch_size, Unset):
            batch_size = UNSET
        else:
            batch_size = self.batch_size

        hidden_dim: int | None | Unset
        if isinstance(self.hidden_dim, Unset):
            hidden_dim = UNSET
        else:
            hidden_dim = self.hidden_dim

        n_envs: int | None | Unset
        if isinstance(self.n_envs, Unset):
            n_envs = UNSET
        else:
            n_envs = self.n_envs

        n_steps: int | None | Unset
        if isinstance(self.n_steps, Unset):
            n_steps = UNSET
        else:
            n_steps = self.n_steps

        max_grad_norm: float | None | Unset
        if isinstance(self.max_grad_norm, Unset):
            max_grad_norm = UNSET
        else:
            max_grad_norm = self.max_grad_norm

        normalize_advantage: bool | None | Unset
        if isinstance(self.normalize_advantage, Unset):
            normalize_advantage = UNSET
        else:
            normalize_advantage = self.normalize_advantage

        alpha: float | None | Unset
        if isinstance(self.alpha, Unset):
            alpha = UNSET
        else:
            alpha = self.alpha

        lambda_: float | None | Unset
        if isinstance(self.lambda_, Unset):
            lambda_ = UNSET
        else:
            lambda_ = self.lambda_

        n_cal: int | None | Unset
        if isinstance(self.n_cal, Unset):
            n_cal = UNSET
        else:
            n_cal = self.n_cal

        n_min: int | None | Unset
        if isinstance(self.n_min, Unset):
            n_min = UNSET
        else:
            n_min = self.n_min

        n_update: int | None | Unset
        if isinstance(self.n_update, Unset):
            n_update = UNSET
        else:
            n_update = self.n_update

        calibration: None | str | Unset
        if isinstance(self.calibration, Unset):
            calibration = UNSET
        elif isinstance(self.calibration, Calibration):
            calibration = self.calibration.value
        else:
            calibration = self.calibration

        calibration_set: None | str | Unset
        if isinstance(self.calibration_set, Unset):
            calibration_set = UNSET
        elif isinstance(self.calibration_set, CalibrationSet):
            calibration_set = self.calibration_set.value
        else:
            calibration_set = self.calibration_set

        aci_eta: float | None | Unset
        if isinstance(self.aci_eta, Unset):
            aci_eta = UNSET
        else:
            aci_eta = self.aci_eta

        tracking_lr: float | None | Unset
        if isinstance(self.tracking_lr, Unset):
            tracking_lr = UNSET
        else:
            tracking_lr = self.tracking_lr

        tracked_window_eta: float | None | Unset
        if isinstance(self.tracked_window_eta, Unset):
            tracked_window_eta = UNSET
        else:
            tracked_window_eta = self.tracked_window_eta

        aci_rollout_eta: float | None | Unset
        if isinstance(self.aci_rollout_eta, Unset):
            aci_rollout_eta = UNSET
        else:
            aci_rollout_eta = self.aci_rollout_eta

        tracking_rollout_lr: float | None | Unset
        if isinstance(self.tracking_rollout_lr, Unset):
            tracking_rollout_lr = UNSET
        else:
            tracking_rollout_lr = self.tracking_rollout_lr

        compare_calibrations: bool | None | Unset
        if isinstance(self.compare_calibrations, Unset):
            compare_calibrations = UNSET
        else:
            compare_calibrations = self.compare_calibrations

        uncertainty_head: bool | None | Unset
        if isinstance(self.uncertainty_head, Unset):
            uncertainty_head = UNSET
        else:
            uncertainty_head = self.uncertainty_head

        conformal: bool | None | Unset
        if isinstance(self.conformal, Unset):
            conformal = UNSET
        else:
            conformal = self.conformal

        adaptive_entropy: bool | None | Unset
        if isinstance(self.adaptive_entropy, Unset):
            adaptive_entropy = UNSET
        else:
            adaptive_entropy = self.adaptive_entropy

        detach_uncertainty: bool | None | Unset
        if isinstance(self.detach_uncertainty, Unset):
            detach_uncertainty = UNSET
        else:
            detach_uncertainty = self.detach_uncertainty

        n_evaluations: int | None | Unset
        if isinstance(self.n_evaluations, Unset):
            n_evaluations = UNSET
        else:
            n_evaluations = self.n_evaluations

        eval_episodes: int | None | Unset
        if isinstance(self.eval_episodes, Unset):
            eval_episodes = UNSET
        else:
            eval_episodes = self.eval_episodes

        eval_seeds: None | str | Unset
        if isinstance(self.eval_seeds, Unset):
            eval_seeds = UNSET
        elif isinstance(self.eval_seeds, EvalSeeds):
            eval_seeds = self.eval_seeds.value
        else:
            eval_seeds = self.eval_seeds

        backend: None | str | Unset
        if isinstance(self.backend, Unset):
            backend = UNSET
        elif isinstance(self.backend, BackendKind):
            backend = self.backend.value
        else:
            backend = self.backend

        certify_episodes: int | None | Unset
        if isinstance(self.certify_episodes, Unset):
            certify_episodes = UNSET
        else:
            certify_episodes = self.certify_episodes

        certify_test_episodes: int | None | Unset
        if isinstance(self.certify_test_episodes, Unset):
            certify_test_episodes = UNSET
        else:
            certify_test_episodes = self.certify_test_episodes

        certify_greedy: bool | None | Unset
        if isinstance(self.certify_greedy, Unset):
            certify_greedy = UNSET
        else:
            certify_greedy = self.certify_greedy

        field_dict: dict[str, Any] = {}

        field_dict.update({})
        if env is not UNSET:
            field_dict["env"] = env
        if env_options is not UNSET:
            field_dict["env_options"] = env_options
        if algorithm is not UNSET:
            field_dict["algorithm"] = algorithm
        if seed is not UNSET:
            field_dict["seed"] = seed
        if total_steps is not UNSET:
            field_dict["total_steps"] = total_steps
        if learning_rate is not UNSET:
            field_dict["learning_rate"] = learning_rate
        if gamma is not UNSET:
            field_dict["gamma"] = gamma
        if gae_lambda is not UNSET:
            field_dict["gae_lambda"] = gae_lambda
        if clip_range is not UNSET:
            field_dict["clip_range"] = clip_range
        if vf_coef is not UNSET:
            field_dict["vf_coef"] = vf_coef
        if ent_coef is not UNSET:
            field_dict["ent_coef"] = ent_coef
        if n_epochs is not UNSET:
            field_dict["n_epochs"] = n_epochs
        if batch_size is not UNSET:
            field_dict["batch_size"] = batch_size
        if hidden_dim is not UNSET:
            field_dict["hidden_dim"] = hidden_dim
        if n_envs is not UNSET:
            field_dict["n_envs"] = n_envs
        if n_steps is not UNSET:
            field_dict["n_steps"] = n_steps
        if max_grad_norm is not UNSET:
            field_dict["max_grad_norm"] = max_grad_norm
        if normalize_advantage is not UNSET:
            field_dict["normalize_advantage"] = normalize_advantage
        if alpha is not UNSET:
            field_dict["alpha"] = alpha
        if lambda_ is not UNSET:
            field_dict["lambda"] = lambda_
        if n_cal is not UNSET:
            field_dict["n_cal"] = n_cal
        if n_min is not UNSET:
            field_dict["n_min"] = n_min
        if n_update is not UNSET:
            field_dict["n_update"] = n_update
        if calibration is not UNSET:
            field_dict["calibration"] = calibration
        if calibration_set is not UNSET:
            field_dict["calibration_set"] = calibration_set
        if aci_eta is not UNSET:
            field_dict["aci_eta"] = aci_eta
        if tracking_lr is not UNSET:
            field_dict["tracking_lr"] = tracking_lr
        if tracked_window_eta is not UNSET:
            field_dict["tracked_window_eta"] = tracked_window_eta
        if aci_rollout_eta is not UNSET:
            field_dict["aci_rollout_eta"] = aci_rollout_eta
        if tracking_rollout_lr is not UNSET:
            field_dict["tracking_rollout_lr"] = tracking_rollout_lr
        if compare_calibrations is not UNSET:
            field_dict["compare_calibrations"] = compare_calibrations
        if uncertainty_head is not UNSET:
            field_dict["uncertainty_head"] = uncertainty_head
        if conformal is not UNSET:
            field_dict["conformal"] = conformal
        if adaptive_entropy is not UNSET:
            field_dict["adaptive_entropy"] = adaptive_entropy
        if detach_uncertainty is not UNSET:
            field_dict["detach_uncertainty"] = detach_uncertainty
        if n_evaluations is not UNSET:
            field_dict["n_evaluations"] = n_evaluations
        if eval_episodes is not UNSET:
            field_dict["eval_episodes"] = eval_episodes
        if eval_seeds is not UNSET:
            field_dict["eval_seeds"] = eval_seeds
        if backend is not UNSET:
            field_dict["backend"] = backend
        if certify_episodes is not UNSET:
            field_dict["certify_episodes"] = certify_episodes
        if certify_test_episodes is not UNSET:
            field_dict["certify_test_episodes"] = certify_test_episodes
        if certify_greedy is not UNSET:
            field_dict["certify_greedy"] = certify_greedy

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.config_overrides_env_options_type_0 import (
            ConfigOverridesEnvOptionsType0,
        )

        d = dict(src_dict)

        def _parse_env(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        env = _parse_env(d.pop("env", UNSET))

        def _parse_env_options(
            data: object,
        ) -> ConfigOverridesEnvOptionsType0 | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                env_options_type_0 = ConfigOverridesEnvOptionsType0.from_dict(data)

                return env_options_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(ConfigOverridesEnvOptionsType0 | None | Unset, data)

        env_options = _parse_env_options(d.pop("env_options", UNSET))

        def _parse_algorithm(data: object) -> Algorithm | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                algorithm_type_0 = Algorithm(data)

                return algorithm_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(Algorithm | None | Unset, data)

        algorithm = _parse_algorithm(d.pop("algorithm", UNSET))

        def _parse_seed(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        seed = _parse_seed(d.pop("seed", UNSET))

        def _parse_total_steps(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        total_steps = _parse_total_steps(d.pop("total_steps", UNSET))

        def _parse_learning_rate(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        learning_rate = _parse_learning_rate(d.pop("learning_rate", UNSET))

        def _parse_gamma(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        gamma = _parse_gamma(d.pop("gamma", UNSET))

        def _parse_gae_lambda(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        gae_lambda = _parse_gae_lambda(d.pop("gae_lambda", UNSET))

        def _parse_clip_range(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        clip_range = _parse_clip_range(d.pop("clip_range", UNSET))

        def _parse_vf_coef(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        vf_coef = _parse_vf_coef(d.pop("vf_coef", UNSET))

        def _parse_ent_coef(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        ent_coef = _parse_ent_coef(d.pop("ent_coef", UNSET))

        def _parse_n_epochs(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        n_epochs = _parse_n_epochs(d.pop("n_epochs", UNSET))

        def _parse_batch_size(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        batch_size = _parse_batch_size(d.pop("batch_size", UNSET))

        def _parse_hidden_dim(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        hidden_dim = _parse_hidden_dim(d.pop("hidden_dim", UNSET))

        def _parse_n_envs(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        n_envs = _parse_n_envs(d.pop("n_envs", UNSET))

        def _parse_n_steps(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        n_steps = _parse_n_steps(d.pop("n_steps", UNSET))

        def _parse_max_grad_norm(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        max_grad_norm = _parse_max_grad_norm(d.pop("max_grad_norm", UNSET))

        def _parse_normalize_advantage(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        normalize_advantage = _parse_normalize_advantage(
            d.pop("normalize_advantage", UNSET)
        )

        def _parse_alpha(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        alpha = _parse_alpha(d.pop("alpha", UNSET))

        def _parse_lambda_(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        lambda_ = _parse_lambda_(d.pop("lambda", UNSET))

        def _parse_n_cal(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        n_cal = _parse_n_cal(d.pop("n_cal", UNSET))

        def _parse_n_min(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        n_min = _parse_n_min(d.pop("n_min", UNSET))

        def _parse_n_update(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        n_update = _parse_n_update(d.pop("n_update", UNSET))

        def _parse_calibration(data: object) -> Calibration | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                calibration_type_0 = Calibration(data)

                return calibration_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(Calibration | None | Unset, data)

        calibration = _parse_calibration(d.pop("calibration", UNSET))

        def _parse_calibration_set(data: object) -> CalibrationSet | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                calibration_set_type_0 = CalibrationSet(data)

                return calibration_set_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(CalibrationSet | None | Unset, data)

        calibration_set = _parse_calibration_set(d.pop("calibration_set", UNSET))

        def _parse_aci_eta(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        aci_eta = _parse_aci_eta(d.pop("aci_eta", UNSET))

        def _parse_tracking_lr(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        tracking_lr = _parse_tracking_lr(d.pop("tracking_lr", UNSET))

        def _parse_tracked_window_eta(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        tracked_window_eta = _parse_tracked_window_eta(
            d.pop("tracked_window_eta", UNSET)
        )

        def _parse_aci_rollout_eta(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        aci_rollout_eta = _parse_aci_rollout_eta(d.pop("aci_rollout_eta", UNSET))

        def _parse_tracking_rollout_lr(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        tracking_rollout_lr = _parse_tracking_rollout_lr(
            d.pop("tracking_rollout_lr", UNSET)
        )

        def _parse_compare_calibrations(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        compare_calibrations = _parse_compare_calibrations(
            d.pop("compare_calibrations", UNSET)
        )

        def _parse_uncertainty_head(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        uncertainty_head = _parse_uncertainty_head(d.pop("uncertainty_head", UNSET))

        def _parse_conformal(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        conformal = _parse_conformal(d.pop("conformal", UNSET))

        def _parse_adaptive_entropy(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        adaptive_entropy = _parse_adaptive_entropy(d.pop("adaptive_entropy", UNSET))

        def _parse_detach_uncertainty(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        detach_uncertainty = _parse_detach_uncertainty(
            d.pop("detach_uncertainty", UNSET)
        )

        def _parse_n_evaluations(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        n_evaluations = _parse_n_evaluations(d.pop("n_evaluations", UNSET))

        def _parse_eval_episodes(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        eval_episodes = _parse_eval_episodes(d.pop("eval_episodes", UNSET))

        def _parse_eval_seeds(data: object) -> EvalSeeds | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                eval_seeds_type_0 = EvalSeeds(data)

                return eval_seeds_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(EvalSeeds | None | Unset, data)

        eval_seeds = _parse_eval_seeds(d.pop("eval_seeds", UNSET))

        def _parse_backend(data: object) -> BackendKind | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                backend_type_0 = BackendKind(data)

                return backend_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(BackendKind | None | Unset, data)

        backend = _parse_backend(d.pop("backend", UNSET))

        def _parse_certify_episodes(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        certify_episodes = _parse_certify_episodes(d.pop("certify_episodes", UNSET))

        def _parse_certify_test_episodes(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        certify_test_episodes = _parse_certify_test_episodes(
            d.pop("certify_test_episodes", UNSET)
        )

        def _parse_certify_greedy(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        certify_greedy = _parse_certify_greedy(d.pop("certify_greedy", UNSET))

        config_overrides = cls(
            env=env,
            env_options=env_options,
            algorithm=algorithm,
            seed=seed,
            total_steps=total_steps,
            learning_rate=learning_rate,
            gamma=gamma,
            gae_lambda=gae_lambda,
            clip_range=clip_range,
            vf_coef=vf_coef,
            ent_coef=ent_coef,
            n_epochs=n_epochs,
            batch_size=batch_size,
            hidden_dim=hidden_dim,
            n_envs=n_envs,
            n_steps=n_steps,
            max_grad_norm=max_grad_norm,
            normalize_advantage=normalize_advantage,
            alpha=alpha,
            lambda_=lambda_,
            n_cal=n_cal,
            n_min=n_min,
            n_update=n_update,
            calibration=calibration,
            calibration_set=calibration_set,
            aci_eta=aci_eta,
            tracking_lr=tracking_lr,
            tracked_window_eta=tracked_window_eta,
            aci_rollout_eta=aci_rollout_eta,
            tracking_rollout_lr=tracking_rollout_lr,
            compare_calibrations=compare_calibrations,
            uncertainty_head=uncertainty_head,
            conformal=conformal,
            adaptive_entropy=adaptive_entropy,
            detach_uncertainty=detach_uncertainty,
            n_evaluations=n_evaluations,
            eval_episodes=eval_episodes,
            eval_seeds=eval_seeds,
            backend=backend,
            certify_episodes=certify_episodes,
            certify_test_episodes=certify_test_episodes,
            certify_greedy=certify_greedy,
        )

        return config_overrides
