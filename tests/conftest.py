import atexit
import os
import re
import shutil
import tempfile

import gymnasium as gym
import numpy as np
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


def newest_id(name: str) -> str:
    """gymnasium's newest version of a toy-text env: CliffWalking-v0 before gymnasium 1.2
    (v1 from 1.2), Taxi-v3 before 1.3 (v4 from 1.3); CI tests the oldest supported."""
    ids = [i for i in gym.registry if re.fullmatch(rf"{name}-v\d+", i)]
    assert ids, f"gymnasium registers no {name}"
    return max(ids, key=lambda i: int(i.rsplit("-v", 1)[1]))


def reached_states(m) -> np.ndarray:
    """The states an episode of the tabular model ``m`` can reach from its start, by a plain
    fixed point written here (independent of rl_envs.solvers.graph). Taxi's table also lists
    states after a delivery, from which a move re-enters a "delivered" state without
    terminating; no episode gets there."""
    edges = np.asarray(m.P > 0).any(axis=1) & ~m.terminal[:, None]
    seen = m.initial > 0
    for _ in range(m.n_states):
        grown = seen | (seen @ edges)
        if (grown == seen).all():
            break
        seen = grown
    return seen
