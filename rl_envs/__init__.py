"""RLBasics: textbook RL environments with their exact models and exact solvers.

Importing this package registers the ``RLBasics/`` environments with gymnasium::

    import gymnasium as gym
    import rl_envs

    env = gym.make("RLBasics/GridWorld-v0")
    sol = rl_envs.solvers.value_iteration(env.unwrapped.model, gamma=env.unwrapped.gamma)
"""

from rl_envs import solvers
from rl_envs.model import TabularModel
from rl_envs.registration import ENV_IDS, register_envs

__all__ = ["ENV_IDS", "TabularModel", "register_envs", "solvers"]
__version__ = "0.1.0"

register_envs()
