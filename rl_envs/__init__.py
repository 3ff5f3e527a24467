"""RLBasics: textbook RL environments with their exact models and exact solvers.

Importing this package registers the ``RLBasics/`` environments with gymnasium::

    import gymnasium as gym
    import rl_envs

    env = gym.make("RLBasics/GridWorld-v0")
    sol = rl_envs.solvers.value_iteration(env.unwrapped.model, gamma=env.unwrapped.gamma)

Layers, lowest first (each imports only from below; none imports ``baselines``):
``checks`` → ``model``, ``lq_system`` → ``solvers`` (pure functions of a model) →
``envs`` (a ``*_model`` builder and a thin Env per system; ``envs.sampling``) →
``text``, ``vector``, ``registration`` → this package → ``cli`` (``envs`` and ``solve``;
the learners add their commands through the ``rlbasics.commands`` entry points).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from rl_envs.registration import ENV_IDS, register_envs

if TYPE_CHECKING:
    from rl_envs import envs, solvers, vector
    from rl_envs.model import TabularModel

__all__ = ["ENV_IDS", "TabularModel", "envs", "register_envs", "solvers", "vector"]
__version__ = "0.1.0"

register_envs()

# Registration needs only entry-point strings; the models, solvers and envs (numpy's and
# scipy's import time) load on first use, so `import rl_envs` stays cheap.
_LAZY = {"TabularModel": "rl_envs.model", "envs": None, "solvers": None, "vector": None}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'rl_envs' has no attribute {name!r}")
    module = _LAZY[name]
    if module is None:
        return importlib.import_module(f"rl_envs.{name}")
    return getattr(importlib.import_module(module), name)
