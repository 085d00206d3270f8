from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define

from ..models.algorithm import Algorithm
from ..models.backend_kind import BackendKind
from ..models.calibration import Calibration
from ..models.calibration_set import CalibrationSet
from ..models.eval_seeds import EvalSeeds
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.train_config_env_options import TrainConfigEnvOptions


T = TypeVar("T", bound="TrainConfig")


@_attrs_define
class TrainConfig:
    """A complete, validated training configuration. Names follow Stable-Baselines3.

    Attributes:
        env (str):
        algorithm (Algorithm): PPO or CP-PPO. They share one code path; the algorithm only picks the defaults of the
            ablation switches (paper Table 4).
        seed (int):
        total_steps (int):
        learning_rate (float):
        gamma (float):
        gae_lambda (float):
        clip_range (float):
        vf_coef (float):
        ent_coef (float):
        n_epochs (int):
        batch_size (int):
        hidden_dim (int):
        n_envs (int):
        n_steps (int):
        max_grad_norm (float):
        normalize_advantage (bool):
        alpha (float): Miscoverage rate: the intervals target 1 - alpha coverage.
        lambda_ (float): lambda of eq. 6: the scale of the adaptive entropy bonus.
        n_cal (int):
        n_min (int):
        n_update (int):
        calibration (Calibration): How q-hat follows the stream during training (agent::conformal has each one's
            guarantee).
        aci_eta (float): ACI's step size eta, per tuple; used only with `calibration = "aci"`.
        uncertainty_head (bool):
        conformal (bool):
        adaptive_entropy (bool):
        n_evaluations (int): Number of evaluations over the run: one every floor(total_steps / n_evaluations) steps.
        eval_episodes (int):
        backend (BackendKind): The burn backend that runs the networks, chosen at run time.
        env_options (TrainConfigEnvOptions | Unset): Keyword arguments of `gymnasium.make(env, **env_options)`, e.g.
            `{"continuous": true}` for
            LunarLander-v3; empty for Gymnasium's defaults.
        calibration_set (CalibrationSet | Unset): Which tuples of the stream form the calibration set.
        tracking_lr (float | Unset): Quantile tracking's step of ln q, per tuple; used only with
            `calibration = "quantile_tracking"`.
        tracked_window_eta (float | Unset): The tracked window's step of ln c per unit of a rollout's miscoverage; used
            only with
            `calibration = "tracked_window"`.
        aci_rollout_eta (float | Unset): The per-rollout ACI's step of the level per rollout; used only with
            `calibration = "aci_per_rollout"`.
        tracking_rollout_lr (float | Unset): The per-rollout quantile tracking's step of ln q per unit of a rollout's
            miscoverage; used
            only with `calibration = "quantile_tracking_per_rollout"`.
        compare_calibrations (bool | Unset): Also score every other calibration (method and set) on this run's stream,
            reported side by
            side in the summary's `calibrations`. The training is the same: the others only watch.
        detach_uncertainty (bool | Unset): The uncertainty head reads the critic's features detached: L_UNC trains the
            head only.
        eval_seeds (EvalSeeds | Unset): The env seeds of a run's evaluation episodes.
        certify_episodes (int | Unset): Calibration episodes M_cal run with the frozen final checkpoint before a service
            job
            succeeds; 0 skips the certification (then `/predict` serves the training window's q-hat).
            The preset's: 1000, or 500 on CartPole-v1, 200 on LunarLander-v3 and 300 on
            BipedalWalker-v3.
        certify_test_episodes (int | Unset): Held-out episodes M_test that measure the certified coverage. The preset's:
            500, or
            250 on CartPole-v1, 100 on LunarLander-v3 and 150 on BipedalWalker-v3.
        certify_greedy (bool | Unset): Also certify the greedy policy (the deterministic action `/predict` returns)
            after the
            sampled one, with the same episode counts, before the job succeeds: twice the
            certification's time. The preset's: on for Pendulum-v1 and Acrobot-v1, where both fit
            in a quarter of the training, off elsewhere (`POST /jobs/{id}/calibrations` with
            `policy: greedy` certifies it later). A config stored before it existed reads as off.
    """

    env: str
    algorithm: Algorithm
    seed: int
    total_steps: int
    learning_rate: float
    gamma: float
    gae_lambda: float
    clip_range: float
    vf_coef: float
    ent_coef: float
    n_epochs: int
    batch_size: int
    hidden_dim: int
    n_envs: int
    n_steps: int
    max_grad_norm: float
    normalize_advantage: bool
    alpha: float
    lambda_: float
    n_cal: int
    n_min: int
    n_update: int
    calibration: Calibration
    aci_eta: float
    uncertainty_head: bool
    conformal: bool
    adaptive_entropy: bool
    n_evaluations: int
    eval_episodes: int
    backend: BackendKind
    env_options: TrainConfigEnvOptions | Unset = UNSET
    calibration_set: CalibrationSet | Unset = UNSET
    tracking_lr: float | Unset = UNSET
    tracked_window_eta: float | Unset = UNSET
    aci_rollout_eta: float | Unset = UNSET
    tracking_rollout_lr: float | Unset = UNSET
    compare_calibrations: bool | Unset = UNSET
    detach_uncertainty: bool | Unset = UNSET
    eval_seeds: EvalSeeds | Unset = UNSET
    certify_episodes: int | Unset = UNSET
    certify_test_episodes: int | Unset = UNSET
    certify_greedy: bool | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        env = self.env

        algorithm = self.algorithm.value

        seed = self.seed

        total_steps = self.total_steps

        learning_rate = self.learning_rate

        gamma = self.gamma

        gae_lambda = self.gae_lambda

        clip_range = self.clip_range

        vf_coef = self.vf_coef

        ent_coef = self.ent_coef

        n_epochs = self.n_epochs

        batch_size = self.batch_size

        hidden_dim = self.hidden_dim

        n_envs = self.n_envs

        n_steps = self.n_steps

        max_grad_norm = self.max_grad_norm

        normalize_advantage = self.normalize_advantage

        alpha = self.alpha

        lambda_ = self.lambda_

        n_cal = self.n_cal

        n_min = self.n_min

        n_update = self.n_update

        calibration = self.calibration.value

        aci_eta = self.aci_eta

        uncertainty_head = self.uncertainty_head

        conformal = self.conformal

        adaptive_entropy = self.adaptive_entropy

        n_evaluations = self.n_evaluations

        eval_episodes = self.eval_episodes

        backend = self.backend.value

        env_options: dict[str, Any] | Unset = UNSET
        if not isinstance(self.env_options, Unset):
            env_options = self.env_options.to_dict()

        calibration_set: str | Unset = UNSET
        if not isinstance(self.calibration_set, Unset):
            calibration_set = self.calibration_set.value

        tracking_lr = self.tracking_lr

        tracked_window_eta = self.tracked_window_eta

        aci_rollout_eta = self.aci_rollout_eta

        tracking_rollout_lr = self.tracking_rollout_lr

        compare_calibrations = self.compare_calibrations

        detach_uncertainty = self.detach_uncertainty

        eval_seeds: str | Unset = UNSET
        if not isinstance(self.eval_seeds, Unset):
            eval_seeds = self.eval_seeds.value

        certify_episodes = self.certify_episodes

        certify_test_episodes = self.certify_test_episodes

        certify_greedy = self.certify_greedy

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "env": env,
                "algorithm": algorithm,
                "seed": seed,
                "total_steps": total_steps,
                "learning_rate": learning_rate,
                "gamma": gamma,
                "gae_lambda": gae_lambda,
                "clip_range": clip_range,
                "vf_coef": vf_coef,
                "ent_coef": ent_coef,
                "n_epochs": n_epochs,
                "batch_size": batch_size,
                "hidden_dim": hidden_dim,
                "n_envs": n_envs,
                "n_steps": n_steps,
                "max_grad_norm": max_grad_norm,
                "normalize_advantage": normalize_advantage,
                "alpha": alpha,
                "lambda": lambda_,
                "n_cal": n_cal,
                "n_min": n_min,
                "n_update": n_update,
                "calibration": calibration,
                "aci_eta": aci_eta,
                "uncertainty_head": uncertainty_head,
                "conformal": conformal,
                "adaptive_entropy": adaptive_entropy,
                "n_evaluations": n_evaluations,
                "eval_episodes": eval_episodes,
                "backend": backend,
            }
        )
        if env_options is not UNSET:
            field_dict["env_options"] = env_options
        if calibration_set is not UNSET:
            field_dict["calibration_set"] = calibration_set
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
        if detach_uncertainty is not UNSET:
            field_dict["detach_uncertainty"] = detach_uncertainty
        if eval_seeds is not UNSET:
            field_dict["eval_seeds"] = eval_seeds
        if certify_episodes is not UNSET:
            field_dict["certify_episodes"] = certify_episodes
        if certify_test_episodes is not UNSET:
            field_dict["certify_test_episodes"] = certify_test_episodes
        if certify_greedy is not UNSET:
            field_dict["certify_greedy"] = certify_greedy

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.train_config_env_options import TrainConfigEnvOptions

        d = dict(src_dict)
        env = d.pop("env")

        algorithm = Algorithm(d.pop("algorithm"))

        seed = d.pop("seed")

        total_steps = d.pop("total_steps")

        learning_rate = d.pop("learning_rate")

        gamma = d.pop("gamma")

        gae_lambda = d.pop("gae_lambda")

        clip_range = d.pop("clip_range")

        vf_coef = d.pop("vf_coef")

        ent_coef = d.pop("ent_coef")

        n_epochs = d.pop("n_epochs")

        batch_size = d.pop("batch_size")

        hidden_dim = d.pop("hidden_dim")

        n_envs = d.pop("n_envs")

        n_steps = d.pop("n_steps")

        max_grad_norm = d.pop("max_grad_norm")

        normalize_advantage = d.pop("normalize_advantage")

        alpha = d.pop("alpha")

        lambda_ = d.pop("lambda")

        n_cal = d.pop("n_cal")

        n_min = d.pop("n_min")

        n_update = d.pop("n_update")

        calibration = Calibration(d.pop("calibration"))

        aci_eta = d.pop("aci_eta")

        uncertainty_head = d.pop("uncertainty_head")

        conformal = d.pop("conformal")

        adaptive_entropy = d.pop("adaptive_entropy")

        n_evaluations = d.pop("n_evaluations")

        eval_episodes = d.pop("eval_episodes")

        backend = BackendKind(d.pop("backend"))

        _env_options = d.pop("env_options", UNSET)
        env_options: TrainConfigEnvOptions | Unset
        if isinstance(_env_options, Unset):
            env_options = UNSET
        else:
            env_options = TrainConfigEnvOptions.from_dict(_env_options)

        _calibration_set = d.pop("calibration_set", UNSET)
        calibration_set: CalibrationSet | Unset
        if isinstance(_calibration_set, Unset):
            calibration_set = UNSET
        else:
            calibration_set = CalibrationSet(_calibration_set)

        tracking_lr = d.pop("tracking_lr", UNSET)

        tracked_window_eta = d.pop("tracked_window_eta", UNSET)

        aci_rollout_eta = d.pop("aci_rollout_eta", UNSET)

        tracking_rollout_lr = d.pop("tracking_rollout_lr", UNSET)

        compare_calibrations = d.pop("compare_calibrations", UNSET)

        detach_uncertainty = d.pop("detach_uncertainty", UNSET)

        _eval_seeds = d.pop("eval_seeds", UNSET)
        eval_seeds: EvalSeeds | Unset
        if isinstance(_eval_seeds, Unset):
            eval_seeds = UNSET
        else:
            eval_seeds = EvalSeeds(_eval_seeds)

        certify_episodes = d.pop("certify_episodes", UNSET)

        certify_test_episodes = d.pop("certify_test_episodes", UNSET)

        certify_greedy = d.pop("certify_greedy", UNSET)

        train_config = cls(
            env=env,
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
            aci_eta=aci_eta,
            uncertainty_head=uncertainty_head,
            conformal=conformal,
            adaptive_entropy=adaptive_entropy,
            n_evaluations=n_evaluations,
            eval_episodes=eval_episodes,
            backend=backend,
            env_options=env_options,
            calibration_set=calibration_set,
            tracking_lr=tracking_lr,
            tracked_window_eta=tracked_window_eta,
            aci_rollout_eta=aci_rollout_eta,
            tracking_rollout_lr=tracking_rollout_lr,
            compare_calibrations=compare_calibrations,
            detach_uncertainty=detach_uncertainty,
            eval_seeds=eval_seeds,
            certify_episodes=certify_episodes,
            certify_test_episodes=certify_test_episodes,
            certify_greedy=certify_greedy,
        )

        return train_config
