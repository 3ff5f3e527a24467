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

import rl_envs
from tests.conftest import SPECS, TABULAR_IDS

IDS = [spec.id for spec in SPECS]
DISCRETE_IDS = [i for i in IDS if isinstance(gym.make(i).action_space, gym.spaces.Discrete)]


def test_every_listed_id_is_registered_under_the_namespace():
    assert sorted(IDS) == sorted(rl_envs.ENV_IDS)
    assert all(i.startswith("RLBasics/") for i in IDS)
    assert len(IDS) >= 4


def test_register_envs_is_idempotent(monkeypatch):
    before = {i: gym.registry[i] for i in rl_envs.ENV_IDS}
    lost = rl_envs.ENV_IDS[0]
    monkeypatch.delitem(gym.registry, lost)  # a missing registration comes back
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # gymnasium warns when an id is overridden
        rl_envs.register_envs()
        rl_envs.register_envs()
    ours = [s.id for s in gym.registry.values() if str(s.entry_point).startswith("rl_envs.")]
    assert sorted(ours) == sorted(rl_envs.ENV_IDS)
    assert gym.registry[lost] == before[lost]
    assert all(gym.registry[i] is before[i] for i in rl_envs.ENV_IDS if i != lost)  # untouched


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
    # SB3 is not installed in scripts/test-oldest.sh's venv: skipped there, run here
    sb3_check_env = pytest.importorskip("stable_baselines3.common.env_checker").check_env
    with warnings.catch_warnings():
        _strict(env_id)
        sb3_check_env(gym.make(env_id), warn=True)


def _rollout(env, seed, steps=60, action_seed=0):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(action_seed)
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        info = sorted((k, np.asarray(v).tolist()) for k, v in info.items())
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            out.append(env.reset()[0])
    return out


def _has_randomness(env_id: str) -> bool:
    """Whether the env draws random numbers: a tabular model with one start state and only
    0/1 transition probabilities does not."""
    model = getattr(gym.make(env_id).unwrapped, "model", None)
    if not isinstance(model, rl_envs.TabularModel):
        return True  # the bandit's q* and rewards, the LQ system's noise
    prob = model.transitions()[2]
    return bool((model.initial > 0).sum() > 1 or ((prob > 0) & (prob < 1)).any())


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_determinism(env_id):
    # the same actions throughout: only the env's own seed differs
    assert _rollout(gym.make(env_id), 7) == _rollout(gym.make(env_id), 7)
    other = _rollout(gym.make(env_id), 8)
    if _has_randomness(env_id):
        assert _rollout(gym.make(env_id), 7) != other
    else:  # CliffRoom: one start, deterministic moves
        assert _rollout(gym.make(env_id), 7) == other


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
    assert set(modes) == {"ansi", "rgb_array", "human"}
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
def test_starts_follow_the_initial_distribution(env_id):
    env = gym.make(env_id)
    p = env.unwrapped.model.initial
    n = 400  # resets with seeds 0 … 399: independent draws from the initial distribution
    counts = np.bincount([env.reset(seed=s)[0] for s in range(n)], minlength=p.size)
    assert (counts[p == 0] == 0).all()
    # every count within 4 binomial standard deviations of n·p (exact where p is 0 or 1)
    assert (np.abs(counts - n * p) <= 4 * np.sqrt(n * p * (1 - p)) + 1e-9).all()


@pytest.mark.parametrize("env_id", TABULAR_IDS)
def test_observations_are_ints_and_info_keys_are_ours(env_id):
    env = gym.make(env_id)
    model = env.unwrapped.model
    obs, info = env.reset(seed=0)
    masked = not model.action_mask.all()
    keys = {"prob", "action_mask"} if masked else {"prob"}
    assert type(obs) is int
    assert set(info) == keys
    if masked:  # the model's mask of the state the env is in
        np.testing.assert_array_equal(info["action_mask"], model.action_mask[obs])
    obs, reward, _, _, info = env.step(int(np.flatnonzero(model.action_mask[obs])[0]))
    assert type(obs) is int and type(reward) is float
    assert set(info) == keys
    if masked:
        np.testing.assert_array_equal(info["action_mask"], model.action_mask[obs])
        np.testing.assert_array_equal(env.unwrapped.action_masks(), model.action_mask[obs])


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
    # numpy integers act as the plain ints they hold: the same steps as a twin's
    env, twin = gym.make(env_id), gym.make(env_id)
    env.reset(seed=0)
    twin.reset(seed=0)
    for action, same in ((np.int64(0), 0), (np.array(1), 1)):
        got, want = env.step(action), twin.step(same)
        assert got[:4] == want[:4]
        assert type(got[0]) is type(want[0])


@pytest.mark.parametrize("env_id", TABULAR_IDS)
def test_model_is_read_only_and_unwrapped(env_id):
    env = gym.make(env_id)
    m = env.unwrapped.model
    assert isinstance(m, rl_envs.TabularModel)
    tables = (m.P.data, m.P.indices, m.P.indptr, m.R.data) if m.is_sparse else (m.P, m.R)
    for arr in (m.terminal, m.initial, m.action_mask, m.reward, *tables, *m.transitions()):
        assert not arr.flags.writeable  # so any write raises ValueError
    assert 0.0 <= env.unwrapped.gamma <= 1.0
    if env.unwrapped.layout is not None:
        grid = env.unwrapped.to_grid(np.arange(m.n_states, dtype=float))
        cells = grid[np.isfinite(grid)]  # every state in exactly one cell
        np.testing.assert_array_equal(np.sort(cells), np.arange(m.n_states))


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
        "'matplotlib', 'pygame', 'numba') if m in sys.modules]; print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
