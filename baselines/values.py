"""Checks of the hyperparameter values a learner is given, before anything trains.

A leaf of :mod:`baselines` (it imports only :mod:`rl_envs.checks`): ``compare``'s plan,
and so a sweep's checks (they plan every run), read one table of how each SB3 (and rl-zoo3
run) hyperparameter is checked, so ``learning_rate: abc`` gets one message everywhere. The
tabular learners check their own keyword arguments (their first step runs those checks).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

from rl_envs.checks import check_bool, check_choice, check_gamma, check_int, check_real

__all__ = ["MAX_BUFFER_SIZE", "check_sb3_values", "yaml_hint"]


def _schedule(name: str, value: Any, *, optional: bool = False) -> None:
    """A step size or clip range: a number > 0, rl-zoo3's ``"lin_X"`` (X > 0, decaying
    linearly to 0) or a callable schedule (``progress_remaining -> value``)."""
    if (optional and value is None) or callable(value):
        return
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            x = float(value[4:])
        except ValueError:
            x = None
        if x is not None and math.isfinite(x) and x > 0:
            return
    try:
        check_real(name, value, low=0.0, low_open=True)
    except ValueError:
        none = "None, " if optional else ""
        raise ValueError(
            f"{name} must be {none}a finite number > 0, 'lin_X' (X > 0: linear decay from X "
            f"to 0) or a schedule (a callable), got {value!r}"
        ) from None


def _train_freq(name: str, value: Any) -> None:
    """SB3's ``train_freq``: a positive integer (steps), or ``[n, "step" | "episode"]``."""
    if isinstance(value, list | tuple) and len(value) == 2:
        check_int(name, value[0], low=1)
        check_choice(f"{name}'s unit", value[1], ("step", "episode"))
        return
    try:
        check_int(name, value, low=1)
    except ValueError:
        raise ValueError(
            f"{name} must be a positive integer or [n, 'step' | 'episode'], got {value!r}"
        ) from None


def _gamma(name: str, value: Any) -> float:
    return check_gamma(value, name)


def _positive_or_none(name: str, value: Any) -> float | None:
    return None if value is None else check_real(name, value, low=0.0, low_open=True)


_UNIT = functools.partial(check_real, low=0.0, high=1.0)
_NON_NEGATIVE = functools.partial(check_real, low=0.0)
_POSITIVE = functools.partial(check_real, low=0.0, low_open=True)
_COUNT = functools.partial(check_int, low=1)
#: The largest replay buffer a run takes: SB3 allocates the whole buffer when the agent is
#: made, at least 24 bytes a transition (observation, next observation, action, reward,
#: flags), so 10^8 transitions are 2.4–4 GB; a larger ``buffer_size`` is refused before
#: anything is allocated (``1e12`` asked numpy for 7.28 TiB).
MAX_BUFFER_SIZE = 10**8
#: How each SB3 (and rl-zoo3 run) hyperparameter value is checked, before any training:
#: numbers are never strings or booleans, counts are integers (``1e4`` is not one).
_SB3_CHECKS: dict[str, Callable[[str, Any], Any]] = {
    "learning_rate": _schedule,
    "clip_range": _schedule,
    "clip_range_vf": functools.partial(_schedule, optional=True),
    "gamma": _gamma,
    "gae_lambda": _UNIT,
    "tau": _UNIT,
    "exploration_fraction": _UNIT,
    "exploration_initial_eps": _UNIT,
    "exploration_final_eps": _UNIT,
    "ent_coef": _NON_NEGATIVE,
    "vf_coef": _NON_NEGATIVE,
    "max_grad_norm": _POSITIVE,
    "rms_prop_eps": _POSITIVE,
    "target_kl": _positive_or_none,
    "buffer_size": functools.partial(check_int, low=1, high=MAX_BUFFER_SIZE),
    "batch_size": _COUNT,
    "n_epochs": _COUNT,
    "n_steps": _COUNT,
    "target_update_interval": _COUNT,
    "stats_window_size": _COUNT,
    "n_envs": _COUNT,
    "learning_starts": functools.partial(check_int, low=0),
    # -1 means: as many gradient steps as environment steps; an SDE sample per rollout
    "gradient_steps": functools.partial(check_int, low=-1),
    "sde_sample_freq": functools.partial(check_int, low=-1),
    "train_freq": _train_freq,
    "normalize_advantage": check_bool,
    "use_sde": check_bool,
    "use_rms_prop": check_bool,
    "optimize_memory_usage": check_bool,
    "policy": functools.partial(
        check_choice, allowed=("MlpPolicy", "CnnPolicy", "MultiInputPolicy")
    ),
}


def check_sb3_values(
    algo: str,
    entry: dict[str, Any],
    gamma: float | None,
    env_id: str = "the env",
    *,
    yaml_file: bool = False,
) -> None:
    """Every SB3 hyperparameter value of ``entry`` that has a type (numbers, counts,
    switches, schedules), checked before any training: ``learning_rate: abc`` is refused
    here, naming the key, rather than by an assertion deep inside SB3. Also the file's
    ``gamma`` against the one the exact truth uses. (``policy_kwargs`` and ``env_wrapper``
    are parsed, and refused if malformed, when the agent is made.) ``yaml_file``: the entry
    was read from the user's YAML file (a refused ``1e-3`` then says how YAML read it)."""
    for key, value in entry.items():
        check = _SB3_CHECKS.get(key)
        if check is not None:
            try:
                check(key, value)
            except ValueError as exc:
                raise ValueError(f"{exc}{yaml_hint(value) if yaml_file else ''}") from None
    if gamma is not None and "gamma" in entry and abs(float(entry["gamma"]) - gamma) > 1e-12:
        raise ValueError(
            f"gamma={entry['gamma']} in the hyperparameters for {env_id}, but the exact truth "
            f"uses the env's gamma={gamma} (give --gamma to choose another)"
        )


def yaml_hint(value: Any) -> str:
    """A string that reads as a number: YAML 1.1 (PyYAML) takes ``1e-3`` for a string."""
    if not isinstance(value, str):
        return ""
    try:
        float(value)
    except ValueError:
        return ""
    mantissa, e, exponent = value.lower().partition("e")
    dotted = value if "." in mantissa else f"{mantissa}.0{e}{exponent}"
    return f" (YAML reads {value} as a string: write {dotted}, or !!float {value})"
