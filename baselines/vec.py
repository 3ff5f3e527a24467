"""Stable-Baselines3's ``VecEnv`` API over the RLBasics batched vector envs.

SB3 has its own vector-env protocol (``step_async``/``step_wait``, resets in the same step,
the final observation in ``infos[i]["terminal_observation"]``). The batched envs of
:mod:`rl_envs.vector` do that in gymnasium's ``SAME_STEP`` autoreset mode, so the adapter
only renames:

    from stable_baselines3 import PPO
    from baselines.vec import make_sb3_vec_env
    venv = make_sb3_vec_env("RLBasics/GridWorld-v0", n_envs=16, seed=0)
    PPO("MlpPolicy", venv).learn(60_000)

It is wrapped in SB3's ``VecMonitor`` (episode returns in ``infos[i]["episode"]``), as
``make_vec_env`` wraps each copy in a ``Monitor``. ``env_method`` is not supported (there are
no per-copy env objects), so sb3-contrib's MaskablePPO needs ``make_vec_env``. Whether the
adapter makes training faster is measured in ``benchmarks/bench_sb3_vec.py``: the env is a
small part of SB3's step.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

import rl_envs  # noqa: F401  (registers the ids)


class SB3VecEnv(VecEnv):
    """``n_envs`` copies of an RLBasics env as one SB3 ``VecEnv``, stepped with arrays."""

    def __init__(self, env_id: str, n_envs: int, **env_kwargs: Any) -> None:
        spec = gym.spec(env_id)
        if spec.vector_entry_point is None:
            raise ValueError(f"{env_id} has no batched vector env (vector_entry_point)")
        self.venv = gym.make_vec(
            env_id,
            num_envs=n_envs,
            vectorization_mode="vector_entry_point",
            autoreset_mode=AutoresetMode.SAME_STEP,
            **env_kwargs,
        )
        super().__init__(n_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        """Every copy resets with its seed (``seed()``) and its options (``set_options()``),
        as DummyVecEnv resets each; copies with the same options reset together."""
        seeds = list(self._seeds)
        groups: dict[str, list[int]] = {}
        for i, options in enumerate(self._options):
            groups.setdefault(repr(sorted(options.items())), []).append(i)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for members in groups.values():
            options = dict(self._options[members[0]])
            if len(members) < self.num_envs:
                options["reset_mask"] = np.isin(np.arange(self.num_envs), members)
            obs, info = self.venv.reset(seed=seeds, options=options or None)
            for i, item in enumerate(_unbatch(info, self.num_envs)):
                if i in members:
                    infos[i] = item
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = infos
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs).astype(np.int64)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        # per-copy dicts as DummyVecEnv gives them: the step's own info (for a copy that
        # ended, its final step's, not its reset's), the final observation, the time limit
        infos = _unbatch(info, self.num_envs)
        if dones.any():
            final = _unbatch(info["final_info"], self.num_envs)
            for i in np.flatnonzero(dones):
                self.reset_infos[i] = infos[i]  # the autoreset's info, as DummyVecEnv keeps it
                infos[i] = final[i]
                infos[i]["terminal_observation"] = info["final_obs"][i]
        for i, out in enumerate(infos):
            out["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    # ------------------------------------------------------------------ what SB3 may ask
    def _indices(self, indices: int | Iterable[int] | None) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    def get_attr(self, attr_name: str, indices: int | Iterable[int] | None = None) -> list[Any]:
        """Attributes of the env kind (all copies share them: the model, gamma, render_mode)."""
        value = getattr(self.venv.unwrapped.single, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(
        self, attr_name: str, value: Any, indices: int | Iterable[int] | None = None
    ) -> None:
        raise AttributeError(f"the copies of a batched env share {attr_name!r}; cannot set it")

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: int | Iterable[int] | None = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Not supported: the copies are rows of arrays, not env objects (so sb3-contrib's
        MaskablePPO, which calls ``env_method("action_masks")``, needs ``make_vec_env``)."""
        raise AttributeError(f"a batched env has no per-copy method {method_name!r}")

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: int | Iterable[int] | None = None
    ) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return [None] * self.num_envs if frames is None else list(frames)


def _unbatch(info: dict[str, Any], n: int) -> list[dict[str, Any]]:
    """gymnasium's batched info (arrays plus ``_key`` masks) as one dict per copy."""
    out: list[dict[str, Any]] = [{} for _ in range(n)]
    for key, value in info.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        for i in np.flatnonzero(info[f"_{key}"]):
            item = value[i]
            out[i][key] = item.copy() if isinstance(item, np.ndarray) else item.item()
    return out


def make_sb3_vec_env(
    env_id: str, n_envs: int = 1, seed: int | None = None, **env_kwargs: Any
) -> VecMonitor:
    """SB3's ``make_vec_env`` for the batched envs: seeded like it (copy i gets seed + i)."""
    venv = SB3VecEnv(env_id, n_envs, **env_kwargs)
    if seed is not None:
        venv.seed(seed)
    return VecMonitor(venv)
