"""The batched vector envs return what gymnasium's SyncVectorEnv over the same env returns,
for the same seeds and actions, in every autoreset mode; and they refuse bad input."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import InvalidAction, ResetNeeded
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

import rl_envs
from rl_envs.vector import KArmedBanditVectorEnv, TabularVectorEnv

VECTOR_IDS = [i for i in rl_envs.ENV_IDS if gym.spec(i).vector_entry_point is not None]
MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]


def pair(env_id, n, mode, **kwargs):
    ours = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs
    )
    sync = gym.make_vec(
        env_id,
        num_envs=n,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        **kwargs,
    )
    return ours, sync


def run_both(ours, sync, steps, seed=0):
    rng = np.random.default_rng(seed)
    assert data_equivalence(ours.reset(seed=seed), sync.reset(seed=seed), exact=True)
    k = ours.single_action_space.n
    for t in range(steps):
        actions = rng.integers(0, k, ours.num_envs)
        got, want = ours.step(actions), sync.step(actions)
        assert data_equivalence(got, want, exact=True), f"step {t}: {got} != {want}"
        assert ours.observation_space.contains(got[0])
        ended = got[2] | got[3]
        if ours.metadata["autoreset_mode"] == AutoresetMode.DISABLED and ended.any():
            options = {"reset_mask": ended}
            got = ours.reset(options=dict(options))
            assert data_equivalence(got, sync.reset(options=dict(options)), exact=True)


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.value)
@pytest.mark.parametrize("env_id", VECTOR_IDS)
def test_the_vector_env_equals_sync_vector_env(env_id, mode):
    ours, sync = pair(env_id, 5, mode)
    assert ours.metadata["autoreset_mode"] == mode
    run_both(ours, sync, 1500)


@pytest.mark.parametrize("env_id", VECTOR_IDS)
def test_partial_resets_between_steps_equal_sync_vector_env(env_id):
    """NEXT_STEP with some copies reset by ``reset_mask`` every 37 steps, whether they are
    mid-episode or waiting for their autoreset (the one-pass step keeps each copy's next row
    and step count between calls; a reset must leave them as SyncVectorEnv would)."""
    short = {"steps": 30} if "Bandit" in env_id else {}  # (its tasks last 1000 pulls)
    ours, sync = pair(env_id, 6, AutoresetMode.NEXT_STEP, **short)
    rng = np.random.default_rng(1)
    assert data_equivalence(ours.reset(seed=3), sync.reset(seed=3), exact=True)
    k = ours.single_action_space.n
    pending = 0
    for t in range(3000):
        waiting = ours.unwrapped.needs_reset
        if t % 37 == 36 or (waiting.any() and rng.random() < 0.3):
            mask = rng.random(6) < 0.5
            mask[t % 6] = True
            mask[np.flatnonzero(waiting)[:1]] = True
            pending += int((waiting & mask).any())
            options = {"reset_mask": mask}
            assert data_equivalence(
                ours.reset(options=dict(options)), sync.reset(options=dict(options)), exact=True
            ), f"reset before step {t}"
        actions = rng.integers(0, k, 6)
        got, want = ours.step(actions), sync.step(actions)
        assert data_equivalence(got, want, exact=True), f"step {t}: {got} != {want}"
    assert pending > 0  # some resets fell on copies waiting for their autoreset


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("RLBasics/KArmedBandit-v0", {"walk_std": 0.01, "steps": 50}),
        ("RLBasics/KArmedBandit-v0", {"q_star": [0.0, 1.0, 0.5], "k": 3}),
        ("RLBasics/CliffRoom-v0", {"step_reward": -2.0}),
        ("RLBasics/TicTacToe-v0", {"opponent": "epsilon-best", "epsilon": 0.3}),
    ],
)
def test_env_arguments_reach_every_copy(env_id, kwargs):
    for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        run_both(*pair(env_id, 4, mode, **kwargs), 400, seed=7)


def test_default_make_vec_uses_the_batched_env_and_copies_draw_their_own_streams():
    envs = gym.make_vec("RLBasics/RobotRoom-v0", num_envs=3)
    assert isinstance(envs.unwrapped, TabularVectorEnv) and envs.unwrapped.max_episode_steps == 100
    # copy i of reset(seed=10) is the single env reset with seed 10 + i
    envs.reset(seed=10)
    singles = [gym.make("RLBasics/RobotRoom-v0") for _ in range(3)]
    for i, e in enumerate(singles):
        e.reset(seed=10 + i)
    for a in np.random.default_rng(0).integers(0, 4, 50):
        obs = envs.step(np.full(3, a))[0]
        assert [e.step(int(a))[0] for e in singles] == obs.tolist()
        if envs.unwrapped.needs_reset.any():
            break


def test_reset_options_and_seed_lists():
    ours, sync = pair("RLBasics/TicTacToe-v0", 3, AutoresetMode.NEXT_STEP)
    board = {"board": [[1, 2, 0], [0, 0, 0], [0, 0, 0]]}
    assert data_equivalence(
        ours.reset(seed=[1, None, 3], options=board),
        sync.reset(seed=[1, None, 3], options=board),
        exact=True,
    )
    assert (ours.reset(options={"state": 5})[0] == 5).all()


def test_render_gives_one_frame_per_copy():
    envs = gym.make_vec("RLBasics/GridWorld-v0", num_envs=2, render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 2 and frames[0].shape == (160, 160, 3)
    text = gym.make_vec("RLBasics/TicTacToe-v0", num_envs=2, render_mode="ansi")
    text.reset(seed=0)
    assert text.render() == ("...\n...\n...\n",) * 2
    assert gym.make_vec("RLBasics/GridWorld-v0", num_envs=2).render() is None


@pytest.mark.parametrize("env_id", ["RLBasics/GridWorld-v0", "RLBasics/KArmedBandit-v0"])
def test_the_human_mode_of_a_single_env_is_refused_by_the_vector_env(env_id):
    """A single env prints its frame on each step in "human" mode; the vector env returns a
    frame per copy from render() and prints nothing, so it refuses the mode."""
    with pytest.raises(ValueError, match=r"^render_mode must be None or one of \['ansi', "):
        gym.make_vec(env_id, num_envs=2, render_mode="human")


@pytest.mark.parametrize(
    ("actions", "match"),
    [
        (np.array([0, 4, 1]), r"actions\[1\] = 4 is not in 0..3"),
        (np.array([0, -1, 1]), r"actions\[1\] = -1 is not in 0..3"),
        (np.array([0, 1]), r"actions must be 3 integers in 0..3"),
        (np.array([0.0, 1.0, 2.0]), r"actions must be 3 integers in 0..3"),
    ],
)
def test_bad_actions_are_named(actions, match):
    envs = gym.make_vec("RLBasics/GridWorld-v0", num_envs=3)
    envs.reset(seed=0)
    with pytest.raises(InvalidAction, match=match):
        envs.step(actions)


def test_bad_arguments_and_misuse_are_named():
    with pytest.raises(ResetNeeded, match="call reset"):
        gym.make_vec("RLBasics/GridWorld-v0", num_envs=2).step(np.zeros(2, int))
    with pytest.raises(ValueError, match="num_envs must be a positive integer"):
        KArmedBanditVectorEnv(0)
    with pytest.raises(ValueError, match="autoreset_mode must be one of"):
        gym.make_vec("RLBasics/GridWorld-v0", num_envs=2, autoreset_mode="sometimes")
    envs = gym.make_vec("RLBasics/GridWorld-v0", num_envs=2)
    with pytest.raises(ValueError, match=r"reset_mask'\] must be a numpy bool array of shape"):
        envs.reset(options={"reset_mask": [True, False]})
    with pytest.raises(ValueError, match="seed must be an int, None or a list of 2 seeds"):
        envs.reset(seed=[1, 2, 3])
    disabled = gym.make_vec(
        "RLBasics/CliffRoom-v0", num_envs=2, autoreset_mode=AutoresetMode.DISABLED
    )
    disabled.reset(seed=0, options={"state": 9})  # next to the goal: moving down ends it
    disabled.step(np.array([2, 2]))
    with pytest.raises(RuntimeError, match="copy 0 has ended: with autoreset_mode DISABLED"):
        disabled.step(np.array([0, 0]))


# ---------------------------------------------------------------- SB3's VecEnv API
def _same_infos(ours, theirs):
    assert ours.keys() == theirs.keys()
    for key, value in theirs.items():
        if key == "episode":  # VecMonitor sums float32 rewards, Monitor float64
            assert ours[key]["l"] == value["l"]
            assert ours[key]["r"] == pytest.approx(value["r"], rel=1e-5, abs=1e-5)
        else:
            np.testing.assert_array_equal(ours[key], value)


@pytest.mark.parametrize(
    "env_id", ["RLBasics/RobotRoom-v0", "RLBasics/TicTacToe-v0", "RLBasics/KArmedBandit-v0"]
)
def test_the_sb3_adapter_equals_make_vec_env(env_id):
    from stable_baselines3.common.env_util import make_vec_env

    from baselines.vec import make_sb3_vec_env

    theirs, ours = make_vec_env(env_id, n_envs=4, seed=3), make_sb3_vec_env(env_id, 4, seed=3)
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(1200):
        actions = rng.integers(0, theirs.action_space.n, 4)
        got, want = ours.step(actions), theirs.step(actions)
        for x, y in zip(got[:3], want[:3], strict=True):
            np.testing.assert_array_equal(x, y)
        for x, y in zip(got[3], want[3], strict=True):
            _same_infos(x, y)
        episodes += int(want[2].sum())
    assert episodes > 0


def test_sb3_trains_on_the_adapter():
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger

    from baselines.vec import SB3VecEnv, make_sb3_vec_env

    venv = make_sb3_vec_env("RLBasics/GridWorld-v0", n_envs=4, seed=0)
    agent = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    agent.set_logger(Logger(folder=None, output_formats=[]))  # no folder in the system temp dir
    agent.learn(512)
    assert agent.num_timesteps == 512
    assert venv.get_attr("gamma") == [0.9] * 4 and venv.env_is_wrapped(object) == [False] * 4
    with pytest.raises(ValueError, match="has no batched vector env"):
        SB3VecEnv("RLBasics/LinearQuadratic-v0", 2)


def test_a_bandit_with_more_arms_than_a_random_block():
    # a reset draws k numbers per copy at once: k = 300 exceeds the 256-number block
    kwargs = {"k": 300, "walk_std": 0.1, "steps": 20}
    for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        run_both(*pair("RLBasics/KArmedBandit-v0", 3, mode, **kwargs), 60)


def test_the_sb3_adapter_passes_reset_options_and_keeps_reset_infos():
    from stable_baselines3.common.env_util import make_vec_env

    from baselines.vec import make_sb3_vec_env

    env_id = "RLBasics/TicTacToe-v0"
    theirs, ours = make_vec_env(env_id, n_envs=3, seed=1), make_sb3_vec_env(env_id, 3, seed=1)
    for venv in (theirs, ours):
        venv.set_options([{"state": 5}, {"state": 5}, {}])
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    inner = ours.unwrapped  # under the VecMonitor
    for x, y in zip(inner.reset_infos, theirs.reset_infos, strict=True):
        _same_infos(x, y)
    rng = np.random.default_rng(0)
    for _ in range(50):
        actions = rng.integers(0, 9, 3)
        ours.step(actions), theirs.step(actions)
        for x, y in zip(inner.reset_infos, theirs.reset_infos, strict=True):
            _same_infos(x, y)


def test_each_bandit_copy_renders_as_a_single_env_in_its_place():
    kwargs = {"k": 4, "steps": 5, "walk_std": 0.5}
    envs = gym.make_vec(
        "RLBasics/KArmedBandit-v0", num_envs=3, render_mode="ansi", max_episode_steps=None, **kwargs
    )
    singles = [gym.make("RLBasics/KArmedBandit-v0", render_mode="ansi", **kwargs) for _ in range(3)]
    envs.reset(seed=4)
    for i, e in enumerate(singles):
        e.reset(seed=4 + i)
    for a in [0, 3, 1, 2]:  # four pulls of five: no copy resets, every task walks
        envs.step(np.full(3, a))
        for e in singles:
            e.step(a)
        frames = envs.render()
        assert frames == tuple(e.render() for e in singles)
        assert all(f"pull {1 + [0, 3, 1, 2].index(a)}/5" in f for f in frames)
    # the copies' tasks differ, and drawing one leaves the single env's task alone
    assert len(set(frames)) == 3
    inner = envs.unwrapped
    before = inner.single.q_star
    inner.render()
    np.testing.assert_array_equal(inner.single.q_star, before)


def test_render_task_and_fixed_q_star():
    env = gym.make("RLBasics/KArmedBandit-v0", k=3, render_mode="ansi").unwrapped
    assert env.fixed_q_star is None
    assert env.render_task([0.5, -1.0, 2.0], 7) == (
        "pull 7/1000  q*: +0.50 -1.00 +2.00  best arm 2\n"
    )
    with pytest.raises(ValueError, match=r"q_star must have shape \(3,\), got \(2,\)"):
        env.render_task([0.0, 1.0], 0)
    with pytest.raises(ValueError, match="pulls must be a non-negative integer, got -1"):
        env.render_task([0.0, 1.0, 2.0], -1)
    fixed = gym.make("RLBasics/KArmedBandit-v0", k=3, q_star=[0.0, 1.0, 0.5]).unwrapped
    np.testing.assert_array_equal(fixed.fixed_q_star, [0.0, 1.0, 0.5])
    with pytest.raises(ValueError, match="read-only"):
        fixed.fixed_q_star[0] = 9.0
    fixed.reset(seed=0)
    np.testing.assert_array_equal(fixed.q_star, fixed.fixed_q_star)


# ------------------------------------------------------- the draw's bucket (many successors)
def _cdf_rows(probs_per_row, K):
    """Rows as SamplingTables lays them out: cumulative, exactly 1 from the last on."""
    rows = np.ones((len(probs_per_row), K))
    for r, p in enumerate(probs_per_row):
        rows[r, : len(p) - 1] = np.cumsum(p)[:-1]
    return rows


def test_the_draw_bucket_finds_the_successor_searchsorted_finds():
    rng = np.random.default_rng(5)
    K = 9
    # no two cuts of a row closer than 2/99 (so that some bucket size separates them)
    weights = [rng.integers(2, 12, m) for m in rng.integers(1, K + 1, 300)]
    probs = [w / w.sum() for w in weights]
    probs += [np.full(m, 1 / m) for m in range(1, K + 1)]  # tic-tac-toe's replies
    rows = _cdf_rows(probs, K)
    found = rl_envs.vector._buckets(rows)
    assert found is not None
    B, row_b, idx_lo, inner = found
    assert B in (4, 8, 16, 32, 64) and 2 ** round(np.log2(B)) == B
    # draws on every cumulative probability, just below it, on every bucket edge, at random
    cuts = np.unique(rows[rows < 1])
    edges = np.arange(int(B)) / B
    u = np.concatenate(
        [cuts, np.nextafter(cuts, 0), edges, np.nextafter(edges[1:], 0), rng.random(2000)]
    )
    r = rng.integers(0, len(rows), u.size)
    r[: len(probs)] = np.arange(len(probs))
    key = row_b[r] + (u * B).astype(np.int64)
    got = idx_lo[key] + (inner[key] <= u)
    want = r * K + np.array(
        [np.searchsorted(rows[i], x, side="right") for i, x in zip(r, u, strict=True)]
    )
    np.testing.assert_array_equal(got, want)


def test_the_draw_bucket_grows_with_the_closest_cuts_and_gives_up_past_its_most():
    K = 4
    assert rl_envs.vector._buckets(_cdf_rows([[0.5, 0.25, 0.25]], K))[0] == 4
    assert rl_envs.vector._buckets(_cdf_rows([[0.3, 0.05, 0.65]], K))[0] == 16  # 0.3 | 0.35
    close = 0.5 / rl_envs.vector.BUCKETS_MAX  # two cuts inside one bucket of the finest cut
    assert rl_envs.vector._buckets(_cdf_rows([[0.6, close, 0.4 - close]], K)) is None


def test_without_buckets_the_whole_rows_give_the_same_steps(monkeypatch):
    """The fallback for rows whose cuts no bucket size separates (or too big tables)."""
    monkeypatch.setattr(rl_envs.vector, "BUCKETS_MAX", 2)
    ours, sync = pair("RLBasics/TicTacToe-v0", 5, AutoresetMode.NEXT_STEP)
    assert ours.unwrapped._buckets is None
    run_both(ours, sync, 600)


@pytest.mark.parametrize("name", ["TicTacToe", "RobotRoom", "ThreeStateMDP", "RecyclingRobot"])
def test_draws_on_the_cuts_take_the_successor_the_single_env_takes(name):
    """The stochastic envs' one-pass step (tic-tac-toe's by buckets, the others' by the cdf's
    columns) fed draws on its rows' cumulative probabilities and just below them, where
    ``<`` and ``<=`` part ways."""
    n = 64
    envs = getattr(rl_envs.vector, f"{name}VectorEnv")(n, max_episode_steps=50)
    assert envs._redirect
    tb = envs.tables
    rng = np.random.default_rng(2)
    envs.reset(seed=0)
    checked = 0
    for _ in range(400):
        s = envs.s.copy()
        legal = tb.action_mask[s]
        a = np.array([rng.choice(np.flatnonzero(m)) for m in legal])
        cdf = tb.cdf[s, a]
        j = rng.integers(0, np.maximum(tb.counts[s * envs._A + a] - 1, 1))
        u = cdf[np.arange(n), j]
        u = np.where(rng.random(n) < 0.5, u, np.nextafter(u, 0))
        u = np.where(u < 1, u, rng.random(n))
        streams = envs.streams
        if streams.common is None or streams.common == streams.block:
            envs.step(a)  # a fresh block is drawn first: not this step
            continue
        streams.cols[streams.common] = u  # and its buckets, as the streams keep them
        if streams.bins:
            streams.bin_cols[streams.common] = np.floor(u * streams.bins)
        waiting = envs.needs_reset.copy()
        t = envs.step(a)[0]
        k = np.array([np.searchsorted(row, x, side="right") for row, x in zip(cdf, u, strict=True)])
        want = tb.next_state[s, a, k]
        np.testing.assert_array_equal(t[~waiting], want[~waiting])
        checked += int((~waiting).sum())
    assert checked > 10_000


def test_the_step_tables_are_built_once_per_model_and_read_only():
    one, two = (rl_envs.vector.TicTacToeVectorEnv(n) for n in (3, 5))
    assert one._next_flat is two._next_flat and one._buckets is two._buckets
    for table in (one._next_flat, one._cdf_rows, one._buckets[2], one._base_flat):
        with pytest.raises(ValueError, match="read-only"):
            table[0] = 1
