"""The ``RLBasics/*`` ids exist only in processes that imported rl_envs (issue 19). A fresh
interpreter (a spawned worker, a Ray task, a script you did not write) raises
``NamespaceNotFound`` on the bare id and works with the ``rl_envs:`` module prefix, as
docs/guides/other-libraries.md says."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

WORKER = """
import gymnasium as gym


def make():
    return gym.make({env_id!r})


if __name__ == "__main__":
    envs = gym.vector.AsyncVectorEnv([make, make], context="spawn")
    obs, _ = envs.reset(seed=0)
    print([int(x) for x in obs])
    envs.close()
"""


def _spawned(env_id: str, tmp_path: Path) -> subprocess.CompletedProcess:
    script = tmp_path / "workers.py"
    script.write_text(WORKER.format(env_id=env_id))
    return subprocess.run([sys.executable, script.name], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300, check=False)  # fmt: skip


@pytest.mark.slow
def test_a_spawned_worker_needs_the_module_prefix(tmp_path: Path) -> None:
    bare = _spawned("RLBasics/GridWorld-v0", tmp_path)
    assert bare.returncode != 0
    assert "NamespaceNotFound: Namespace RLBasics not found" in bare.stderr
    prefixed = _spawned("rl_envs:RLBasics/GridWorld-v0", tmp_path)
    assert prefixed.returncode == 0, prefixed.stderr
    import rl_envs  # noqa: F401  (in this process: the same envs, the same seeded starts)

    here = gym.vector.SyncVectorEnv([lambda: gym.make("RLBasics/GridWorld-v0")] * 2)
    assert prefixed.stdout.strip() == str([int(x) for x in here.reset(seed=0)[0]])
