"""The rsl-rl-lib 5.x train config, built fresh from the composed config on every call:
rsl-rl pops keys from the dict it is given, so a dict is never reused."""

from __future__ import annotations

from lunarexp.robot.symmetry import augmentation


def rsl_rl_train_cfg(cfg) -> dict:
    """A fresh rsl-rl train config (runner, PPO, actor and critic MLPs, symmetry augmentation) from
    ``cfg.ppo``."""
    p = cfg.ppo
    model = {
        "class_name": "MLPModel",
        "activation": str(p.activation),
        "obs_normalization": bool(p.obs_normalization),
    }
    return {
        "num_steps_per_env": int(p.num_steps_per_env),
        "save_interval": int(p.save_interval),
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "actor": {
            **model,
            "hidden_dims": [int(x) for x in p.actor_hidden_dims],
            "distribution_cfg": {
                "class_name": "GaussianDistribution",
                "init_std": float(p.init_std),
            },
        },
        "critic": {**model, "hidden_dims": [int(x) for x in p.critic_hidden_dims]},
        "algorithm": {
            "class_name": "PPO",
            "learning_rate": float(p.learning_rate),
            "entropy_coef": float(p.entropy_coef),
            "clip_param": float(p.clip_param),
            "gamma": float(p.gamma),
            "lam": float(p.lam),
            "num_mini_batches": int(p.num_mini_batches),
            "num_learning_epochs": int(p.num_learning_epochs),
            "max_grad_norm": float(p.max_grad_norm),
            "value_loss_coef": float(p.value_loss_coef),
            "use_clipped_value_loss": bool(p.use_clipped_value_loss),
            "schedule": str(p.schedule),
            "desired_kl": float(p.desired_kl),
            "symmetry_cfg": _symmetry_cfg(p),
        },
        "check_for_nan": bool(p.check_for_nan),
    }


def _symmetry_cfg(p) -> dict | None:
    """rsl-rl's symmetry extension over the robot's mirror group (None: off)."""
    mirrors = tuple(str(m) for m in p.symmetry)
    if not mirrors:
        return None
    coeff = float(p.symmetry_mirror_loss_coeff)
    return {
        "use_data_augmentation": bool(p.symmetry_augmentation),
        "use_mirror_loss": coeff > 0,
        "mirror_loss_coeff": coeff,
        "data_augmentation_func": augmentation(mirrors),
    }
