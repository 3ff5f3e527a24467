"""Conformance of every registered RLBasics env (gymnasium's tests/envs/test_envs.py style)."""

import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import InvalidAction
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import rl_envs
from tests.conftest import SPECS, TABULAR_IDS

IDS = [spec.id for spec in SPECS]
DISCRETE_IDS = [i for i in IDS if isinstance(gym.make(i).action_space, gym.spaces.Discrete)]


def test_every_listed_id_is_registered_under_the_namespace():
    assert sorted(IDS) == sorted(rl_envs.ENV_IDS)
    assert all(i.startswith("RLBasics/") for i in IDS)
    assert len(IDS) >= 4


def test_register_envs_is_idempotent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rl_envs.register_envs()
        rl_envs.register_envs()
    assert sorted(s.id for s in SPECS) == sorted(rl_envs.ENV_IDS)


#: The checkers' *recommendations* a physical system declines on purpose: its state and
#: control are in the deck's units (u = θ1·x + θ2 with the textbook θ), not rescaled to
#: [-1, 1], and the state is unbounded. Anything else they say is an error.
_RECOMMENDATIONS = (
    r".*(symmetric and normalized|minimum value is -infinity|maximum value is infinity)"
)


def _strict(env_id: str) -> None:
    warnings.simplefilter("error")
    if isinstance(gym.make(env_id).action_space, gym.spaces.Box):
        warnings.filterwarnings("default", message=_RECOMMENDATIONS)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        _strict(env_id)
        gym_check_env(env.unwrapped, skip_render_check=False)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    with warnings.catch_warnings():
        _strict(env_id)
        sb3_check_env(gym.make(env_id), warn=True)


def _rollout(env, seed, steps=60):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        info = sorted((k, np.asarray(v).tolist()) for k, v in info.items())
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            out.append(env.reset()[0])
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_determinism(env_id):
    assert _rollout(gym.make(env_id), 7) == _rollout(gym.make(env_id), 7)
    assert _rollout(gym.make(env_id), 7) != _rollout(gym.make(env_id), 8)


@pytest.mark.parametrize("env_id", IDS)
def test_pickled_env_continues_identically(env_id):
    env = gym.make(env_id)
    env.reset(seed=3)
    env.step(0)
    clone = pickle.loads(pickle.dumps(env))
    for a in [1, 0, 1, 1, 0, 0, 1]:
        assert env.step(a)[:4] == clone.step(a)[:4]


@pytest.mark.parametrize("env_id", IDS)
def test_every_render_mode(env_id):
    modes = gym.make(env_id).metadata["render_modes"]
    assert set(modes) == {"ansi", "rgb_array"}
    ansi = gym.make(env_id, render_mode="ansi")
    ansi.reset(seed=0)
    text = ansi.render()
    assert isinstance(text, str) and text.endswith("\n")
    rgb = gym.make(env_id, render_mode="rgb_array")
    rgb.reset(seed=0)
    frame = rgb.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    rgb.step(0)
    assert rgb.render().shape == frame.shape
    with (
        pytest.warns(UserWarning, match="render_mode"),
        pytest.raises(ValueError, match="render_mode must be one of"),
    ):
        gym.make(env_id, render_mode="bogus")


@pytest.mark.parametrize("env_id", TABULAR_IDS)
def test_pickled_model_is_equal_and_read_only(env_id):
    env = gym.make(env_id)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.unwrapped.model == env.unwrapped.model
    for arr in clone.unwrapped.model.transitions():
        assert not arr.flags.writeable


@pytest.mark.parametrize("env_id", TABULAR_IDS)
def test_starts_lie_in_the_initial_distribution(env_id):
    starts = {gym.make(env_id).reset(seed=s)[0] for s in range(50)}
    assert starts <= set(np.flatnonzero(gym.make(env_id).unwrapped.model.initial))


@pytest.mark.parametrize("env_id", TABULAR_IDS)
def test_observations_are_ints_and_info_keys_are_ours(env_id):
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    masked = not env.unwrapped.model.action_mask.all()
    keys = {"prob", "action_mask"} if masked else {"prob"}
    assert type(obs) is int
    assert set(info) == keys
    obs, reward, _, _, info = env.step(0)
    assert type(obs) is int and type(reward) is float
    assert set(info) == keys
    if masked:
        np.testing.assert_array_equal(info["action_mask"], env.unwrapped.action_masks())


@pytest.mark.parametrize("env_id", DISCRETE_IDS)
@pytest.mark.parametrize("action", [-1, 4, 3.0, "up", None])
def test_invalid_action_is_rejected(env_id, action):
    env = gym.make(env_id)
    env.reset(seed=0)
    if action == 4:
        action = env.action_space.n
    with pytest.raises(InvalidAction, match="action"):
        env.step(action)


@pytest.mark.parametrize("env_id", DISCRETE_IDS)
def test_numpy_integer_actions_are_accepted(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    env.step(np.int64(0))
    env.step(np.array(1))


@pytest.mark.parametrize("env_id", TABULAR_IDS)
def test_model_is_read_only_and_unwrapped(env_id):
    env = gym.make(env_id)
    m = env.unwrapped.model
    assert isinstance(m, rl_envs.TabularModel)
    for arr in (m.terminal, m.initial, m.action_mask, m.reward, *m.transitions()):
        assert not arr.flags.writeable
    with pytest.raises(ValueError):
        if m.is_sparse:
            m.P.data[0] = 0.5
        else:
            m.P[0, 0, 0] = 0.5
    assert 0.0 <= env.unwrapped.gamma <= 1.0
    if env.unwrapped.layout is not None:
        grid = env.unwrapped.to_grid(np.arange(m.n_states, dtype=float))
        assert np.nansum(grid) == m.n_states * (m.n_states - 1) / 2


def _longest_episode(m):
    """The most steps any action sequence can take before a terminal state, or
    ``n_states + 1`` if some sequence can go on forever (the live states have a cycle)."""
    indptr, nxt, _, _ = m.transitions()
    rows = np.repeat(np.arange(indptr.size - 1), np.diff(indptr))
    src, dst = rows // m.n_actions, nxt
    done = m.terminal.copy()
    for depth in range(1, m.n_states + 1):
        open_dst = ~done[dst]
        blocked = np.zeros(m.n_states, bool)
        blocked[src[open_dst]] = True
        newly = ~done & ~blocked
        if not newly.any():
            return m.n_states + 1
        done |= newly
        if done.all():
            return depth
    return m.n_states + 1


@pytest.mark.parametrize("env_id", TABULAR_IDS)
def test_continuing_tasks_are_truncated(env_id):
    env = gym.make(env_id)
    if env.spec.max_episode_steps is None:
        # only a game that ends by itself may go without a limit: no state can be revisited
        assert _longest_episode(env.unwrapped.model) <= env.unwrapped.model.n_states
    if not env.unwrapped.model.terminal.any():
        # continuing tasks start uniformly, so every state's value is learned
        np.testing.assert_allclose(env.unwrapped.model.initial, 1 / env.unwrapped.model.n_states)


def test_make_without_import_through_module_prefix():
    code = (
        "import sys, gymnasium as gym; env = gym.make('rl_envs:RLBasics/GridWorld-v0'); "
        "env.reset(seed=0); print(env.unwrapped.model.n_states)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "25"


def test_import_does_not_pull_in_heavy_packages():
    code = (
        "import sys, rl_envs; heavy = [m for m in ('torch', 'stable_baselines3', "
        "'matplotlib', 'pygame') if m in sys.modules]; print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
