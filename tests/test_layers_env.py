"""The env layer's shape: the single and the vector env sample one public object, the model's
:class:`~rl_envs.envs.sampling.SamplingTables`; the vector env reads nothing private of the
envs it batches; nothing but the model writes into a model; and seeded trajectories of every
registered env, single and vector, are bit for bit those recorded before the layers were
redrawn (issue 17, at commit d551aad)."""

import ast
import copy
import dataclasses
import hashlib
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import rl_envs
from rl_envs.envs import SamplingTables, TabularEnv
from rl_envs.envs.sampling import ROW_LISTS_MAX

ROOT = Path(rl_envs.__file__).resolve().parent.parent
TABULAR_IDS = [i for i in rl_envs.ENV_IDS if isinstance(gym.make(i).unwrapped, TabularEnv)]
VECTOR_IDS = [i for i in rl_envs.ENV_IDS if gym.spec(i).vector_entry_point is not None]


# ---------------------------------------------------------------------------- static checks
def _private(attr: str) -> bool:
    return attr.startswith("_") and not (attr.startswith("__") and attr.endswith("__"))


def _is_self(node: ast.AST) -> bool:
    return isinstance(node, ast.Name) and node.id in ("self", "cls")


def private_reads_of_others(path: Path) -> list[str]:
    """Every ``x._name`` (and ``getattr(x, "_name")``) in ``path`` whose ``x`` is not plainly
    ``self`` or ``cls`` (``self.single._name`` counts: it is another object's)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Attribute) and _private(node.attr) and not _is_self(node.value):
            found.append(f"{path.name}:{node.lineno} {ast.unparse(node)}")
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("getattr", "setattr", "hasattr", "delattr")
            and len(node.args) >= 2
            and isinstance(node.args[1], ast.Constant)
            and isinstance(node.args[1].value, str)
            and _private(node.args[1].value)
            and not _is_self(node.args[0])
        ):
            found.append(f"{path.name}:{node.lineno} {ast.unparse(node)}")
    return found


def test_the_finder_of_private_reads_finds_them(tmp_path):
    code = tmp_path / "bad.py"
    code.write_text(
        "def f(self, single, cls):\n"
        "    self._ok, cls._ok, single.__class__, single.public\n"
        "    single._cdf\n"
        "    self.single._masks[0]\n"
        "    getattr(single, '_q')\n"
        "    getattr(self, '_fine')\n"
    )
    assert sorted(f.split(" ", 1)[1] for f in private_reads_of_others(code)) == [
        "getattr(single, '_q')",
        "self.single._masks",
        "single._cdf",
    ]


@pytest.mark.parametrize(
    "path",
    [ROOT / "rl_envs" / "vector.py", *sorted((ROOT / "rl_envs" / "envs").glob("*.py"))],
    ids=lambda p: p.name,
)
def test_the_env_layer_reads_nothing_private_of_another_object(path):
    assert private_reads_of_others(path) == []


_MUTATORS = {"setdefault", "update", "pop", "popitem", "clear", "__setitem__", "__delitem__"}


def _a_dict_of(node: ast.AST) -> ast.AST | None:
    """The object whose ``__dict__`` ``node`` is (``x.__dict__`` or ``vars(x)``), or None."""
    if isinstance(node, ast.Attribute) and node.attr == "__dict__":
        return node.value
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "vars"
        and node.args
    ):
        return node.args[0]
    return None


def writes_into_others(path: Path, *, own_module: bool = False) -> list[str]:
    """Every write into the ``__dict__`` of an object other than ``self``, and (unless
    ``own_module``: the model's own file, which builds its sparse matrices so) every
    ``object.__setattr__``/``__delattr__`` on an object other than ``self``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        targets: list[ast.AST] = []
        if isinstance(node, (ast.Assign, ast.Delete)):
            targets = list(node.targets)
        elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
            targets = [node.target]
        for t in targets:
            owner = _a_dict_of(t.value) if isinstance(t, ast.Subscript) else None
            if owner is not None and not _is_self(owner):
                found.append(f"{path.name}:{node.lineno} {ast.unparse(t)}")
        if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Attribute):
            continue
        owner = _a_dict_of(node.func.value)
        if owner is not None and node.func.attr in _MUTATORS and not _is_self(owner):
            found.append(f"{path.name}:{node.lineno} {ast.unparse(node)}")
        if (
            not own_module
            and isinstance(node.func.value, ast.Name)
            and node.func.value.id == "object"
            and node.func.attr in ("__setattr__", "__delattr__")
            and node.args
            and not _is_self(node.args[0])
        ):
            found.append(f"{path.name}:{node.lineno} {ast.unparse(node)}")
    return found


def test_the_finder_of_dict_writes_finds_them(tmp_path):
    code = tmp_path / "bad.py"
    code.write_text(
        "def f(self, model):\n"
        "    self.__dict__['x'] = 1\n"
        "    model.__dict__['_sampling_tables'] = 1\n"
        "    model.__dict__.setdefault('y', 2)\n"
        "    vars(model)['z'] = 3\n"
        "    object.__setattr__(model, 'w', 4)\n"
        "    object.__setattr__(self, 'v', 5)\n"
        "    model.__dict__.get('u')\n"
    )
    assert sorted(f.split(" ", 1)[1] for f in writes_into_others(code)) == [
        "model.__dict__.setdefault('y', 2)",
        "model.__dict__['_sampling_tables']",
        "object.__setattr__(model, 'w', 4)",
        "vars(model)['z']",
    ]


def test_no_module_writes_into_a_models_dict():
    # the model keeps what other layers derive from it itself (TabularModel.derived)
    files = sorted((ROOT / "rl_envs").rglob("*.py")) + sorted((ROOT / "baselines").rglob("*.py"))
    found = [
        hit
        for path in files
        for hit in writes_into_others(path, own_module=path == ROOT / "rl_envs" / "model.py")
    ]
    assert found == []


_MODEL_ATTRIBUTES = {f.name for f in dataclasses.fields(rl_envs.model.TabularModel)} | {
    "_n_actions",
    "_flat",
    "_reward",
}


@pytest.mark.parametrize("env_id", TABULAR_IDS)
def test_sampling_leaves_on_the_model_only_its_sampling_tables(env_id):
    envs = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    envs.step(np.zeros(2, np.int64))
    single = gym.make(env_id).unwrapped
    single.reset(seed=0)
    single.step(0)
    for model in (envs.unwrapped.model, single.model):
        extra = set(model.__dict__) - _MODEL_ATTRIBUTES - {"_sampling_tables"}
        assert "_sampling_tables" in model.__dict__
        if model is envs.unwrapped.model:  # and the vector env's flat tables
            assert len(extra) == 1 and extra.pop().startswith("_vector_step_tables_")
        else:
            assert extra == set()


# ---------------------------------------------------------------------------- the tables
def test_derived_values_are_kept_once_and_never_replace_the_models_own():
    model = gym.make("RLBasics/RobotRoom-v0").unwrapped.model
    calls = []
    first = model.derived("_example", lambda m: calls.append(m) or object())
    assert model.derived("_example", lambda m: calls.append(m) or object()) is first
    assert calls == [model]
    for name in ("_flat", "_reward", "_n_actions", "P", "example"):
        with pytest.raises(
            ValueError, match=f"name must start with '_' and not be one of .*{name}"
        ):
            model.derived(name, lambda m: None)
    # no part of the model's value: equal models, and copies derive their own
    twin = pickle.loads(pickle.dumps(model))
    assert twin == model and "_example" not in twin.__dict__
    assert "_example" not in dataclasses.replace(model).__dict__


def test_every_env_of_a_model_shares_its_tables():
    env = gym.make("RLBasics/TicTacToe-v0").unwrapped
    other = gym.make("RLBasics/TicTacToe-v0").unwrapped  # the builder caches the model
    assert other.model is env.model
    assert env.tables is other.tables is SamplingTables.of(env.model)
    envs = gym.make_vec(
        "RLBasics/TicTacToe-v0", num_envs=2, vectorization_mode="vector_entry_point"
    )
    assert envs.unwrapped.tables is env.tables and envs.unwrapped.single.tables is env.tables
    room = gym.make("RLBasics/RobotRoom-v0").unwrapped
    assert room.tables is SamplingTables.of(room.model) and room.tables is not env.tables


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copied_env_samples_its_own_models_tables(how):
    env = gym.make("RLBasics/RobotRoom-v0").unwrapped
    env.reset(seed=0)
    env.step(0)
    clone = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    assert clone.model is not env.model and clone.tables is SamplingTables.of(clone.model)
    assert not clone.tables.cdf.flags.writeable
    assert [clone.step(a)[:4] for a in (0, 1, 2, 3) * 5] == [
        env.step(a)[:4] for a in (0, 1, 2, 3) * 5
    ]


def test_the_tables_are_read_only():
    tables = gym.make("RLBasics/ThreeStateMDP-v0").unwrapped.tables
    arrays = {f.name: getattr(tables, f.name) for f in dataclasses.fields(tables)}
    arrays.pop("masked")
    assert len(arrays) == 9
    for arr in arrays.values():
        with pytest.raises(ValueError, match="read-only"):
            arr.flat[0] = 0
        with pytest.raises(ValueError, match="cannot set WRITEABLE flag"):
            arr.setflags(write=True)
    with pytest.raises(dataclasses.FrozenInstanceError):
        tables.cdf = tables.cdf


@pytest.mark.parametrize("env_id", TABULAR_IDS)
def test_the_tables_are_the_model_as_documented(env_id):
    model = gym.make(env_id).unwrapped.model
    tb = SamplingTables.of(model)
    S, A, K = tb.cdf.shape
    assert model.n_states == S and model.n_actions == A
    for arr in (tb.next_state, tb.prob, tb.reward):
        assert arr.shape == (S, A, K)
    counts = tb.counts
    assert counts.shape == (S * A,) and counts.max() == K
    real = np.arange(K)[None, :] < counts[:, None]  # (S·A, K): entries that are successors
    nxt, prob, rew, cdf = (x.reshape(S * A, K) for x in (tb.next_state, tb.prob, tb.reward, tb.cdf))
    # padding is zero, and the cdf exactly 1 from each row's last successor on
    assert not nxt[~real].any() and not prob[~real].any() and not rew[~real].any()
    last = np.arange(K)[None, :] >= (counts - 1)[:, None]
    assert (cdf[last] == 1.0).all()
    np.testing.assert_array_equal(cdf[~last], np.cumsum(prob, axis=1)[~last])
    # successors by decreasing probability, ties by state index
    later = real[:, 1:]
    assert (prob[:, 1:][later] <= prob[:, :-1][later]).all()
    tie = later & (prob[:, 1:] == prob[:, :-1])
    assert (nxt[:, 1:][tie] > nxt[:, :-1][tie]).all()
    # row by row the model's transitions, exactly: same successors, probabilities, rewards
    rows = np.repeat(np.arange(S * A), counts)
    order = np.lexsort((nxt[real], rows))
    indptr, m_next, m_prob, m_rew = model.transitions()
    np.testing.assert_array_equal(np.diff(indptr), counts)
    np.testing.assert_array_equal(nxt[real][order], m_next)
    np.testing.assert_array_equal(prob[real][order], m_prob)
    np.testing.assert_array_equal(rew[real][order], m_rew)
    # the start distribution, the terminal states and the action sets
    np.testing.assert_array_equal(tb.init_states, np.flatnonzero(model.initial))
    init_cdf = np.cumsum(model.initial[tb.init_states])
    np.testing.assert_array_equal(tb.init_cdf[:-1], init_cdf[:-1])
    assert tb.init_cdf[-1] == 1.0
    np.testing.assert_array_equal(tb.terminal, model.terminal)
    np.testing.assert_array_equal(tb.action_mask, model.action_mask)
    assert tb.masked == bool((~model.action_mask).any())
    # the Python-list rows a single env steps through are the same rows without padding
    assert tb.fits_row_lists == (tb.cdf.size <= ROW_LISTS_MAX)
    lists, terminal = tb.row_lists
    assert terminal == model.terminal.tolist() and len(lists) == S * A
    for i in np.random.default_rng(0).choice(S * A, min(S * A, 200), replace=False):
        n = counts[i]
        assert lists[i] == (
            cdf[i, :n].tolist(),
            nxt[i, :n].tolist(),
            rew[i, :n].tolist(),
            prob[i, :n].tolist(),
        )


# ---------------------------------------------------------------------------- pinned runs
#: A RobotRoom of 89,401 states: 1,072,812 table entries, more than ROW_LISTS_MAX, so the
#: single env steps through the numpy tables rather than the Python lists.
BIG_ROOM = ["S" + "." * 298] + ["." * 299] * 297 + ["." * 298 + "+"]


def _feed(h, x):
    if isinstance(x, dict):
        h.update(b"{")
        for k in sorted(x):
            h.update(str(k).encode() + b":")
            _feed(h, x[k])
        h.update(b"}")
    elif isinstance(x, (tuple, list)):
        h.update(b"(")
        for v in x:
            _feed(h, v)
        h.update(b")")
    elif x is None:
        h.update(b"None")
    else:
        a = np.asarray(x)
        if a.dtype == object:
            h.update(b"O" + str(a.shape).encode())
            for v in a.ravel():
                _feed(h, v)
        else:
            h.update(a.dtype.str.encode() + str(a.shape).encode() + a.tobytes())


def _actions(space, rng, n=None):
    if isinstance(space, gym.spaces.Discrete):
        return int(rng.integers(0, space.n)) if n is None else rng.integers(0, space.n, n)
    return rng.uniform(-3.0, 3.0, size=(1,)).astype(np.float32)


def single_run(env_id, kwargs, seed, steps, options=None):
    """``(digest, episodes, return)`` of a seeded run through ``gym.make``: every reset's
    and step's output, bit for bit, with seeded random actions."""
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(seed)
    h = hashlib.sha256()
    _feed(h, env.reset(seed=seed, options=options))
    episodes, rewards = 0, 0.0
    for _ in range(steps):
        out = env.step(_actions(env.action_space, rng))
        _feed(h, out)
        rewards += out[1]
        if out[2] or out[3]:
            episodes += 1
            _feed(h, env.reset(options=options))
    return h.hexdigest()[:32], episodes, rewards


def vector_run(env_id, kwargs, mode, seed, steps, n=4, options=None):
    """The same for ``n`` copies of the batched vector env in autoreset ``mode``."""
    envs = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs
    )
    rng = np.random.default_rng(seed)
    h = hashlib.sha256()
    _feed(h, envs.reset(seed=seed, options=options))
    episodes, rewards = 0, 0.0
    for _ in range(steps):
        out = envs.step(_actions(envs.single_action_space, rng, n))
        _feed(h, out)
        rewards += float(out[1].sum())
        ended = out[2] | out[3]
        episodes += int(ended.sum())
        if mode == AutoresetMode.DISABLED and ended.any():
            _feed(h, envs.reset(options={**(options or {}), "reset_mask": ended}))
    return h.hexdigest()[:32], episodes, rewards


NEXT, SAME, OFF = AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED
WALK = {"walk_std": 0.01, "steps": 50}
FIXED = {"q_star": [0.0, 1.0, 0.5], "k": 3, "steps": 40}
EPS = {"opponent": "epsilon-best", "epsilon": 0.3}
BOARD = {"board": [[1, 2, 0], [0, 0, 0], [0, 0, 0]]}
_NAMES = [i.split("/")[1].removesuffix("-v0") for i in rl_envs.ENV_IDS]

#: case -> (env id, kwargs, seed, steps, reset options)
SINGLE_CASES = {
    **{
        f"{name}-seed{seed}": (env_id, {}, seed, 300, None)
        for env_id, name in zip(rl_envs.ENV_IDS, _NAMES, strict=True)
        for seed in (0, 7)
    },
    "KArmedBandit-walk": ("RLBasics/KArmedBandit-v0", WALK, 3, 300, None),
    "KArmedBandit-fixed": ("RLBasics/KArmedBandit-v0", FIXED, 3, 300, None),
    "TicTacToe-epsilon-best": ("RLBasics/TicTacToe-v0", EPS, 3, 300, None),
    "RobotRoom-big": ("RLBasics/RobotRoom-v0", {"desc": BIG_ROOM}, 3, 300, None),
    "TicTacToe-board": ("RLBasics/TicTacToe-v0", {}, 5, 200, BOARD),
    "CliffRoom-state": ("RLBasics/CliffRoom-v0", {}, 5, 200, {"state": 3}),
}
#: case -> (env id, kwargs, autoreset mode, seed, steps, reset options)
VECTOR_CASES = {
    **{
        f"{i.split('/')[1].removesuffix('-v0')}-{mode.value}": (i, {}, mode, 0, 200, None)
        for i in VECTOR_IDS
        for mode in (NEXT, SAME, OFF)
    },
    "KArmedBandit-walk": ("RLBasics/KArmedBandit-v0", WALK, NEXT, 3, 200, None),
    "KArmedBandit-fixed": ("RLBasics/KArmedBandit-v0", FIXED, NEXT, 3, 200, None),
    "TicTacToe-epsilon-best": ("RLBasics/TicTacToe-v0", EPS, SAME, 3, 200, None),
    "RobotRoom-big": ("RLBasics/RobotRoom-v0", {"desc": BIG_ROOM}, NEXT, 3, 200, None),
    "TicTacToe-board": ("RLBasics/TicTacToe-v0", {}, NEXT, 5, 200, BOARD),
}

#: Recorded at commit d551aad, before the sampling tables became public (issue 17).
SINGLE_PINNED = {
    "GridWorld-seed0": ("40153f342795de336977d73e74488fef", 3, -12.0),
    "GridWorld-seed7": ("942b1fcef4da30b30f19792839dac4ce", 3, -19.0),
    "RobotRoom-seed0": ("d499dde7f4d0bf3c8eca5345c786f45c", 5, -14.999999999999893),
    "RobotRoom-seed7": ("43f478f2351528868d0ade783bbfd358", 10, -11.999999999999915),
    "CliffRoom-seed0": ("5e2d3f9a782049bc931fd08e4a50a35b", 2, -322.0),
    "CliffRoom-seed7": ("8833d07b7a8dfbf047f922f82b38209b", 2, -307.0),
    "RecyclingRobot-seed0": ("3f8ef752f6911fa5643e79a4fff0efd3", 3, 341.0),
    "RecyclingRobot-seed7": ("003f7d9a3936f1bb05a0205b3baaf7f4", 3, 349.0),
    "ThreeStateMDP-seed0": ("40d92c4ee1b2d93918c7d967c04c4aee", 1, -570.0),
    "ThreeStateMDP-seed7": ("e22ef8afddd7d534d356eb18f62cb573", 1, -90.0),
    "TicTacToe-seed0": ("e7c97c4c4ea141caeee849c8f4b6dbe9", 90, 2.0),
    "TicTacToe-seed7": ("96eda709fb34b632190346f3c35fca7e", 92, 10.0),
    "KArmedBandit-seed0": ("48be1bd0ac404ef160c32900358339ff", 0, -3.9673799277444264),
    "KArmedBandit-seed7": ("79b71a334f5b53e2b5e3bfc5334a5444", 0, -119.28534287916675),
    "LinearQuadratic-seed0": ("1f09f2bab8efd240168a261ae2ed27be", 6, -43520443.83761078),
    "LinearQuadratic-seed7": ("e38e59efcde826dda06345a21be2fd83", 6, -118469944.84113137),
    "KArmedBandit-walk": ("f644800db02935c5d1116e55ba808614", 6, 28.25893771501618),
    "KArmedBandit-fixed": ("968bb3c2ead2716ca7af638121a23cdc", 7, 162.86421507294276),
    "TicTacToe-epsilon-best": ("abee5e52bcf5148bafeeb3e1dabb5be1", 102, 1.0),
    "RobotRoom-big": ("dc9a17e1274a189a370873b162081c89", 3, -11.99999999999992),
    "TicTacToe-board": ("eaaa19452001de25fa92fcbba6ebe6e7", 96, 10.0),
    "CliffRoom-state": ("080edaa7114988b4895fb536f0d86840", 3, -236.0),
}
VECTOR_PINNED = {
    "GridWorld-NextStep": ("3ea150d232d7523cf9093ab0cda2020b", 4, -44.0),
    "GridWorld-SameStep": ("761661746234ed3b945f4712a7cce5b1", 8, -34.0),
    "GridWorld-Disabled": ("92644560689edf394491a488c2768a68", 8, -34.0),
    "RobotRoom-NextStep": ("a76047982463c5e9739dc50a1d54802b", 19, -43.23999999999989),
    "RobotRoom-SameStep": ("9a9cc99c19a90ad49951044cfe001411", 19, -32.0),
    "RobotRoom-Disabled": ("eddca30ca4c273490847d541e1ff3526", 19, -32.0),
    "CliffRoom-NextStep": ("8410d224357d0bc05990c9da60f22f38", 5, -870.0),
    "CliffRoom-SameStep": ("bb871a8fc8dd7ff164f6c318e86b701b", 5, -875.0),
    "CliffRoom-Disabled": ("09c6923380c40a8679178fd0296f4a52", 5, -875.0),
    "RecyclingRobot-NextStep": ("be8bb22a302e918be4360a21d4c5da44", 4, 913.0),
    "RecyclingRobot-SameStep": ("c49d549948857fb7736d09b57c0f8e31", 8, 904.0),
    "RecyclingRobot-Disabled": ("ebb0dd98f074b49298ebb4c92cfce233", 8, 904.0),
    "ThreeStateMDP-NextStep": ("fd3de312d5021fe0da16e0f32dec9cb5", 4, -480.0),
    "ThreeStateMDP-SameStep": ("d9918b33c98690419b16e14818e26a8c", 4, -480.0),
    "ThreeStateMDP-Disabled": ("6d910d02a3cf23d0cde739678615dcfa", 4, -480.0),
    "TicTacToe-NextStep": ("704d3d6bdb8d4a19ca4377bf6cf98eec", 188, 17.0),
    "TicTacToe-SameStep": ("833d82541c52ababb100929ddede8d54", 248, 26.0),
    "TicTacToe-Disabled": ("9521eb55692eb4d3dedaff39c1cfece4", 248, 26.0),
    "KArmedBandit-NextStep": ("0d09cf0d15b818d542c3019ba913781a", 0, 61.0323496219444),
    "KArmedBandit-SameStep": ("0d09cf0d15b818d542c3019ba913781a", 0, 61.0323496219444),
    "KArmedBandit-Disabled": ("0d09cf0d15b818d542c3019ba913781a", 0, 61.0323496219444),
    "KArmedBandit-walk": ("4d61992f7586362f2f8df7c47b110988", 12, 69.3803451152262),
    "KArmedBandit-fixed": ("c5e3468ea2785951188886fe6535c56e", 16, 413.5463791586932),
    "TicTacToe-epsilon-best": ("72dad4b701ed5262236394e87dc07875", 251, 8.0),
    "RobotRoom-big": ("3f0bbf2d4aefd100fdcde3c54daadfd7", 4, -31.840000000000025),
    "TicTacToe-board": ("e7dbb7e2014a852c14a521866c2401b4", 193, 12.0),
}


@pytest.mark.parametrize("case", list(SINGLE_CASES))
def test_seeded_single_env_runs_are_the_recorded_ones(case):
    env_id, kwargs, seed, steps, options = SINGLE_CASES[case]
    assert single_run(env_id, kwargs, seed, steps, options) == SINGLE_PINNED[case]


@pytest.mark.parametrize("case", list(VECTOR_CASES))
def test_seeded_vector_env_runs_are_the_recorded_ones(case):
    env_id, kwargs, mode, seed, steps, options = VECTOR_CASES[case]
    assert vector_run(env_id, kwargs, mode, seed, steps, options=options) == VECTOR_PINNED[case]


def test_every_registered_env_has_pinned_runs():
    assert {c[0] for c in SINGLE_CASES.values()} == set(rl_envs.ENV_IDS)
    assert {c[0] for c in VECTOR_CASES.values()} == set(VECTOR_IDS)
    assert len(set(SINGLE_PINNED.values())) == len(SINGLE_PINNED)  # runs that differ
