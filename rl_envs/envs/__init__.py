"""The lecture environments: a pure ``*_model`` builder and a thin Env class per file."""

from rl_envs.envs.bandit import KArmedBanditEnv
from rl_envs.envs.base import TabularEnv
from rl_envs.envs.cliff_room import CliffRoomEnv, cliff_room_model
from rl_envs.envs.grid import GridLayout
from rl_envs.envs.gridworld import GridWorldEnv, gridworld_model
from rl_envs.envs.linear_quadratic import LinearQuadraticEnv, LQSystem
from rl_envs.envs.recycling_robot import RecyclingRobotEnv, recycling_robot_model
from rl_envs.envs.robot_room import RobotRoomEnv, robot_room_model
from rl_envs.envs.sampling import SamplingTables
from rl_envs.envs.three_state_mdp import (
    ThreeStateMDPEnv,
    markov_chain_model,
    three_state_mdp_model,
)
from rl_envs.envs.tic_tac_toe import TicTacToeEnv, tic_tac_toe_model

__all__ = [
    "CliffRoomEnv",
    "GridLayout",
    "GridWorldEnv",
    "KArmedBanditEnv",
    "LQSystem",
    "LinearQuadraticEnv",
    "RecyclingRobotEnv",
    "RobotRoomEnv",
    "SamplingTables",
    "TabularEnv",
    "ThreeStateMDPEnv",
    "TicTacToeEnv",
    "cliff_room_model",
    "gridworld_model",
    "markov_chain_model",
    "recycling_robot_model",
    "robot_room_model",
    "three_state_mdp_model",
    "tic_tac_toe_model",
]
