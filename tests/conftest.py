import atexit
import os
import shutil
import tempfile

import gymnasium as gym
import pytest

# torch keeps a compile cache in the system temp dir; give it a folder this run owns
_TORCH_CACHE = tempfile.mkdtemp(prefix="rlbasics-tests-torch-")
os.environ.setdefault("TORCHINDUCTOR_CACHE_DIR", _TORCH_CACHE)
atexit.register(shutil.rmtree, _TORCH_CACHE, ignore_errors=True)

import rl_envs  # noqa: E402  (after the environment above, before anything imports torch)

#: Every spec this package registers: the conformance tests cover a new env the moment it
#: is registered.
SPECS = [spec for spec in gym.registry.values() if str(spec.entry_point).startswith("rl_envs.")]
TABULAR_IDS = [
    spec.id for spec in SPECS if isinstance(gym.make(spec.id).unwrapped, rl_envs.envs.TabularEnv)
]


@pytest.fixture(params=TABULAR_IDS)
def tabular_id(request: pytest.FixtureRequest) -> str:
    return request.param
