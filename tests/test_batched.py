"""The batched learners: per seed, exactly the single learner's run for that seed (tables,
visits, episode counts, every callback snapshot), on every tabular env; their random numbers
exactly numpy's; their comparisons exactly compare's."""

import gymnasium as gym
import numpy as np
import pytest

import rl_envs
from baselines import compare
from baselines.batched import BATCHED, _Draws, batched_learn, batched_runs
from baselines.kernels import KERNELS, have_numba
from baselines.tabular import LEARNERS
from rl_envs.envs import TabularEnv

TABULAR = [i for i in rl_envs.ENV_IDS if isinstance(gym.make(i).unwrapped, TabularEnv)]
MULT = 0x2360ED051FC65DA44385DF649FCCF645  # PCG64's 128-bit multiplier
#: (algo, engine): every learner in lockstep, and the ones with a kernel compiled too
ENGINE_CASES = [(a, "numpy") for a in BATCHED] + [(a, "numba") for a in KERNELS]
needs_numba = pytest.mark.skipif(not have_numba(), reason="numba is not installed")


def _engines(cases):
    return [pytest.param(a, e, marks=needs_numba) if e == "numba" else (a, e) for a, e in cases]


def _single(env_id, algo, seed, steps, eval_freq, env_kwargs=None, **kwargs):
    snaps = []

    def callback(t, learned):
        table = learned.Q if learned.Q is not None else learned.V
        snaps.append((t, table.copy()))

    result = LEARNERS[algo](
        gym.make(env_id, **(env_kwargs or {})),
        steps=steps,
        rng=np.random.default_rng(seed),
        callback=callback,
        eval_freq=eval_freq,
        **kwargs,
    )
    return result, snaps


def _assert_equal_runs(
    env_id, algo, seeds, steps, eval_freq, env_kwargs=None, engine="auto", **kwargs
):
    snaps = {i: [] for i in range(len(seeds))}

    def callback(i, t, learned):
        table = learned.Q if learned.Q is not None else learned.V
        snaps[i].append((t, table.copy()))

    batch = batched_learn(
        env_id,
        algo,
        seeds,
        steps=steps,
        callback=callback,
        eval_freq=eval_freq,
        env_kwargs=env_kwargs,
        engine=engine,
        **kwargs,
    )
    assert len(batch) == len(seeds)
    for i, seed in enumerate(seeds):
        one, one_snaps = _single(env_id, algo, seed, steps, eval_freq, env_kwargs, **kwargs)
        got = batch[i]
        assert got.algo == one.algo
        for name in ("Q", "V", "policy", "visits"):
            a, b = getattr(one, name), getattr(got, name)
            assert (a is None) == (b is None), name
            if a is not None:
                assert a.dtype == b.dtype and np.array_equal(a, b), (name, seed)
        assert (got.steps, got.episodes) == (one.steps, one.episodes)
        assert [t for t, _ in snaps[i]] == [t for t, _ in one_snaps]
        assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(snaps[i], one_snaps, strict=True))
    return batch


@pytest.mark.slow
@pytest.mark.parametrize("env_id", TABULAR)
@pytest.mark.parametrize(("algo", "engine"), _engines(ENGINE_CASES))
def test_every_seed_equals_its_single_run_on_every_env(env_id, algo, engine):
    # 1000 steps: many episodes ending at different times per seed, every seed's
    # exploration and ties; snapshots every 200 steps, as compare's callback takes them
    batch = _assert_equal_runs(env_id, algo, [0, 7], 1000, 200, engine=engine)
    # the seeds differ (they are not one run copied)
    tables = [r.Q if r.Q is not None else r.V for r in batch]
    assert not np.array_equal(tables[0], tables[1])


@pytest.mark.parametrize(
    ("env_id", "algo", "kwargs"),
    [
        ("RLBasics/CliffRoom-v0", "q-learning", {"epsilon": 0.5, "epsilon_final": 0.05,
                                                  "epsilon_decay_steps": 700, "alpha_decay": 0.1}),
        ("RLBasics/GridWorld-v0", "sarsa", {"epsilon": 1.0, "epsilon_final": 0.0,
                                            "epsilon_decay_steps": 1000, "alpha": 0.2}),
        ("RLBasics/RobotRoom-v0", "q-learning-f", {"kappa": 5.0, "epsilon": 0.0}),
        ("RLBasics/RecyclingRobot-v0", "n-step-td", {"n": 3, "alpha_decay": 0.0}),
        ("RLBasics/GridWorld-v0", "mc", {"alpha": 0.1, "tail_tol": 0.05}),
        ("RLBasics/GridWorld-v0", "mc-every-visit", {"policy": np.full(25, 2)}),
        ("RLBasics/ThreeStateMDP-v0", "mc-control", {"first_visit": False, "epsilon": 0.3}),
        ("RLBasics/GridWorld-v0", "mc-control", {"tail_tol": 0.05, "epsilon": 0.5}),
        ("RLBasics/TicTacToe-v0", "mc-es", {"first_visit": False}),
        ("RLBasics/CliffRoom-v0", "td0", {"gamma": 0.5}),
    ],
)  # fmt: skip
def test_hyperparameters_reach_the_batch_as_the_single_learner_takes_them(env_id, algo, kwargs):
    _assert_equal_runs(env_id, algo, [3, 4], 2000, 300, engine="numpy", **kwargs)
    if algo in KERNELS and have_numba():
        _assert_equal_runs(env_id, algo, [3, 4], 2000, 300, engine="numba", **kwargs)


@pytest.mark.parametrize("engine", ["numpy", pytest.param("numba", marks=needs_numba)])
def test_env_kwargs_and_a_budget_that_is_not_a_multiple_of_eval_freq(engine):
    kwargs = {"desc": ["S..+", ".#.-", "...."]}
    _assert_equal_runs(
        "RLBasics/RobotRoom-v0", "q-learning", [0, 5], 1234, 500, env_kwargs=kwargs, engine=engine
    )
    _assert_equal_runs(
        "RLBasics/RobotRoom-v0", "mc-es", [2], 777, 100, env_kwargs=kwargs, engine=engine
    )
    # a time limit of the caller's, and a γ given to the learner
    _assert_equal_runs(
        "RLBasics/CliffRoom-v0", "sarsa", [1], 900, 450, engine=engine, gamma=0.9,
        env_kwargs={"max_episode_steps": 7},
    )  # fmt: skip


@needs_numba
def test_the_kernels_run_many_seeds_far_faster_than_the_lockstep():
    """The point of the kernels, measured loosely in one process (the benchmark measures
    it properly): 64 seeds of Q-learning on RobotRoom, 20,000 steps each."""
    import time

    def seconds(engine):
        start = time.perf_counter()
        batched_learn("RLBasics/RobotRoom-v0", "q-learning", range(64), steps=20_000, engine=engine)
        return time.perf_counter() - start

    seconds("numba")  # compiled (or loaded from numba's cache) outside the timing
    fast, slow = min(seconds("numba") for _ in range(2)), seconds("numpy")
    assert fast * 5 < slow, (fast, slow)  # measured: 0.1 s against 2.7 s


def test_the_generic_choice_for_many_actions_equals_the_coded_one(monkeypatch):
    import baselines.batched as batched

    monkeypatch.setattr(batched, "_CODED_MAX_A", 0)  # as for an env with > 10 actions
    _assert_equal_runs("RLBasics/TicTacToe-v0", "q-learning", [0, 1], 600, 200)
    _assert_equal_runs("RLBasics/CliffRoom-v0", "sarsa", [2], 600, 200)


@pytest.mark.parametrize("engine", ["numpy", pytest.param("numba", marks=needs_numba)])
def test_one_seed_and_repeated_seeds(engine):
    a, b = batched_learn("RLBasics/GridWorld-v0", "sarsa", [4, 4], steps=500, engine=engine)
    (c,) = batched_learn("RLBasics/GridWorld-v0", "sarsa", [4], steps=500, engine=engine)
    assert np.array_equal(a.Q, b.Q) and np.array_equal(a.Q, c.Q)


def test_the_engine_is_chosen_and_refused_by_name(monkeypatch):
    import baselines.batched as batched

    args = ("RLBasics/GridWorld-v0", "q-learning", [0])
    with pytest.raises(ValueError, match=r"engine must be one of \['auto', 'numba', 'numpy'\]"):
        batched_learn(*args, steps=10, engine="cuda")
    with pytest.raises(ValueError, match=r"engine='numba': td0 has no kernel; the kernels are"):
        batched_learn("RLBasics/GridWorld-v0", "td0", [0], steps=10, engine="numba")
    assert batched._engine("auto", "td0") == "numpy"
    assert batched._engine("auto", "q-learning") == ("numba" if have_numba() else "numpy")
    monkeypatch.setattr(batched, "have_numba", lambda: False)  # as on a machine without it
    assert batched._engine("auto", "q-learning") == "numpy"
    missing = r"needs numba: pip install 'rlbasics\[baselines\]'"
    with pytest.raises(ModuleNotFoundError, match=missing):
        batched_learn(*args, steps=10, engine="numba")
    (got,) = batched_learn(*args, steps=300)  # auto: the lockstep, the same run
    (want,) = batched_learn(*args, steps=300, engine="numpy")
    assert np.array_equal(got.Q, want.Q)


# ---------------------------------------------------------------- the random numbers
def _primed(raw: int) -> np.random.Generator:
    """A PCG64 generator whose next raw output is ``raw`` (state chosen so: hi = 0)."""
    bg = np.random.PCG64(0)
    inc = 2 * 12345 + 1
    pre = ((raw - inc) * pow(MULT, -1, 2**128)) % 2**128
    state = bg.state
    state["state"] = {"state": pre, "inc": inc}
    state["has_uint32"], state["uinteger"] = 0, 0
    bg.state = state
    return np.random.Generator(bg)


@pytest.mark.parametrize("few", [0, 12, 100])  # integers row by row, vectorised, or both
def test_draws_equal_numpy_for_any_mix_of_calls(few):
    rng = np.random.default_rng(123)
    n, calls = 16, 3000
    kinds = rng.integers(0, 3, (calls, n))  # 0: random(), 1: integers(k), 2: nothing
    ks = rng.integers(1, 10, (calls, n))
    ks[::7] = 1  # integers(1) draws nothing
    seeds = list(range(100, 100 + n))
    refs = [np.random.default_rng(s) for s in seeds]
    draws = _Draws([np.random.default_rng(s) for s in seeds], block=64)  # many refills
    draws.few = few
    for c in range(calls):
        kind, k = kinds[c], ks[c].astype(np.uint64)
        u = draws.random(kind == 0)
        j = draws.below(k, (kind == 1) & (k > 1))
        for i, ref in enumerate(refs):
            if kind[i] == 0:
                assert u[i] == ref.random()
            elif kind[i] == 1:
                assert int(j[i]) == ref.integers(int(k[i]))
    assert draws.seed63() == [int(r.integers(2**63)) for r in refs]


def test_lemire_rejection_is_numpy_s():
    # low half 0: integers(3) rejects it (0 < (2^32 - 3) % 3 = 1) and uses the high half
    raw = 0xF0000000_00000000
    expected = _primed(raw).integers(3)
    assert expected == (0xF0000000 * 3) >> 32 == 2  # the rejected draw would give 0
    for few in (0, 1):  # the vectorised path and the row-by-row one
        draws = _Draws([_primed(raw)])
        draws.few = few
        assert int(draws.below(np.array([3], np.uint64), np.array([True]))[0]) == expected


# ---------------------------------------------------------------- the comparisons
@pytest.mark.parametrize("engine", ["numpy", pytest.param("numba", marks=needs_numba)])
def test_batched_runs_equal_compare_but_the_wall_time(engine):
    seeds = [0, 3]
    got = batched_runs("RLBasics/CliffRoom-v0", "q-learning", seeds, timesteps=3000, engine=engine)
    for seed, c in zip(seeds, got, strict=True):
        want = compare("RLBasics/CliffRoom-v0", algo="q-learning", seed=seed, timesteps=3000)
        a, b = want.to_dict(), c.to_dict()
        a.pop("wall_seconds"), b.pop("wall_seconds")
        assert a == b
        assert c.report == want.report


def test_batched_runs_judge_masked_and_prediction_envs_as_compare():
    cases = [
        ("RLBasics/TicTacToe-v0", "q-learning"),
        ("RLBasics/GridWorld-v0", "td0"),
        ("RLBasics/RobotRoom-v0", "mc-control"),
    ]
    for env_id, algo in cases:
        (c,) = batched_runs(env_id, algo, [1], timesteps=1000, eval_freq=250)
        want = compare(env_id, algo=algo, seed=1, timesteps=1000, eval_freq=250)
        a, b = want.to_dict(), c.to_dict()
        a.pop("wall_seconds"), b.pop("wall_seconds")
        assert a == b


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("args", "kwargs", "error", "match"),
    [
        (("RLBasics/GridWorld-v0", "afterstate-td", [0]), {}, ValueError, "algo must be one of"),
        (("RLBasics/GridWorld-v0", "q-learning", []), {}, ValueError, "at least one seed"),
        (("RLBasics/GridWorld-v0", "q-learning", [0, -1]), {}, ValueError, r"seeds\[1\]"),
        (("RLBasics/GridWorld-v0", "q-learning", [0]), {"alpha": 2.0}, ValueError, "alpha"),
        (("RLBasics/GridWorld-v0", "q-learning", [0]), {"lr": 0.1}, TypeError, "lr"),
        (("RLBasics/GridWorld-v0", "mc-es", [0]), {"exploring_starts": False}, TypeError,
         "exploring_starts"),
        (("RLBasics/KArmedBandit-v0", "q-learning", [0]), {}, TypeError, "tabular env"),
    ],
)  # fmt: skip
def test_bad_arguments_are_named(args, kwargs, error, match):
    with pytest.raises(error, match=match):
        batched_learn(*args, steps=100, **kwargs)


@pytest.mark.parametrize("engine", ["numpy", pytest.param("numba", marks=needs_numba)])
def test_a_batch_too_big_for_memory_is_refused_before_it_is_built(engine):
    import tracemalloc

    from baselines.batched import MAX_SEEDS

    tracemalloc.start()
    with pytest.raises(ValueError, match=r"90,000 seeds (in lockstep )?on RLBasics/TicTacToe-v0 "
                       r"would need about [\d.]+ GiB .* run fewer seeds at once"):  # fmt: skip
        batched_learn("RLBasics/TicTacToe-v0", "q-learning", range(90_000), steps=10, engine=engine)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 2**28  # refused from the estimate: not a table of the 82 GiB was built
    with pytest.raises(ValueError, match=f"more than {MAX_SEEDS:,}: split them"):
        batched_learn("RLBasics/GridWorld-v0", "q-learning", range(MAX_SEEDS + 1), steps=10)
