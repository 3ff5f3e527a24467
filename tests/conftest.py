import gymnasium as gym
import pytest

import rl_envs

#: Every spec this package registers: the conformance tests cover a new env the moment it
#: is registered.
SPECS = [spec for spec in gym.registry.values() if str(spec.entry_point).startswith("rl_envs.")]
TABULAR_IDS = [
    spec.id for spec in SPECS if isinstance(gym.make(spec.id).unwrapped, rl_envs.envs.TabularEnv)
]


@pytest.fixture(params=TABULAR_IDS)
def tabular_id(request: pytest.FixtureRequest) -> str:
    return request.param
