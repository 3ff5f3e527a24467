"""The deep sweep's entries (issue 20): every run of ``sweeps/deep.toml`` plans, its
"defaults" variants are SB3's own defaults, and one seed of each new or changed shipped
entry reaches the exact optimum within a budget measured to be enough (the verdict asserted,
not a tautology: the same entries at the measured failing settings are not optimal)."""

from __future__ import annotations

import inspect
from collections import Counter
from pathlib import Path

import gymnasium as gym
import pytest

from baselines import compare
from baselines.config import load_hyperparams
from baselines.plan import plan_run
from baselines.sb3 import algo_class
from baselines.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]
DEEP = ROOT / "sweeps" / "deep.toml"
ROBOT = "RLBasics/RecyclingRobot-v0"
THREE = "RLBasics/ThreeStateMDP-v0"
ROOM = "RLBasics/RobotRoom-v0"
#: env x algo x the discount the truth uses (None: the env's own) that issue 20 adds
ADDED = [(env, algo, gamma) for env, gammas in ((ROBOT, (None,)), (THREE, (None, 0.95)))
         for algo in ("dqn", "ppo") for gamma in gammas]  # fmt: skip


@pytest.fixture(scope="module")
def sweep():
    return load_sweep(DEEP)  # plans every run, or raises SweepError naming the line


def _shipped(run) -> bool:
    """A run of the shipped entry (at most its gamma replaced by the env's own)."""
    return set(run.hyperparams) <= {"gamma"}


@pytest.mark.parametrize("env_id, algo, gamma", ADDED)
def test_every_added_entry_plans(env_id, algo, gamma):
    plan = plan_run(env_id, algo=algo, gamma=gamma)
    own = 0.9  # both envs' textbook discount, which the shipped entries write
    assert plan.entry["gamma"] == (own if gamma is None else gamma)
    assert plan.entry == {**load_hyperparams(algo, env_id), "gamma": plan.entry["gamma"]}
    # the sweep's way to judge under another discount: the env made with it
    if gamma is not None:
        kwargs = {"gamma": gamma}
        plan = plan_run(env_id, algo=algo, env_kwargs=kwargs, hyperparams={"gamma": gamma})
        assert plan.entry["gamma"] == gamma
        with pytest.raises(ValueError, match=r"gamma=0.9 in the hyperparameters"):
            plan_run(env_id, algo=algo, env_kwargs=kwargs)  # the entry's 0.9 is refused


def test_the_deep_sweep_runs_each_added_entry_and_sb3s_defaults_on_five_seeds(sweep):
    seeds = Counter((r.env_id, r.algo, r.env_kwargs.get("gamma"), _shipped(r)) for r in sweep.runs)
    for env_id, algo, gamma in ADDED:
        assert seeds[(env_id, algo, gamma, True)] == 5, (env_id, algo, gamma)
        assert seeds[(env_id, algo, gamma, False)] == 5, (env_id, algo, gamma)
    for run in sweep.runs:
        if run.env_kwargs:  # a discount the env is made with, and the entry's replaced
            assert run.env_kwargs == {"gamma": 0.95} and run.hyperparams["gamma"] == 0.95


def _sb3_defaults(algo: str) -> dict:
    params = inspect.signature(algo_class(algo).__init__).parameters.values()
    return {p.name: p.default for p in params if p.default is not inspect.Parameter.empty}


def test_the_defaults_variants_are_sb3s_defaults(sweep):
    # what compare(hyperparams="defaults") trains: SB3's constructor defaults, one env, no
    # wrapper, only γ set; the sweep writes them as overrides of every key an entry sets
    others = [r for r in sweep.runs if not _shipped(r)]
    assert others
    for run in others:
        entry = dict(run.plan["entry"])
        shipped = load_hyperparams(run.algo, run.env_id)
        assert entry["n_timesteps"] == shipped["n_timesteps"]  # the shipped budget
        own = gym.make(run.env_id).unwrapped.gamma  # the env's textbook discount
        assert entry["gamma"] == run.env_kwargs.get("gamma", own)
        assert entry.get("policy", "MlpPolicy") == "MlpPolicy"
        assert entry.get("n_envs", 1) == 1 and not entry.get("env_wrapper")
        assert entry.get("policy_kwargs", "dict()") == "dict()"
        defaults = _sb3_defaults(run.algo)
        rest = set(entry) - {"n_timesteps", "gamma", "policy", "n_envs", "env_wrapper",
                             "policy_kwargs"}  # fmt: skip
        for key in rest:
            assert entry[key] == defaults[key], (run.run_id, key)
        plan = plan_run(run.env_id, algo=run.algo, hyperparams="defaults",
                        env_kwargs=dict(run.env_kwargs))  # fmt: skip
        assert plan.budget == run.plan["budget"]


# ------------------------------------------------------------------ shipped entries, slow
@pytest.mark.slow
def test_the_shipped_dqn_entry_goes_through_the_fire():
    # seed 4 at γ = 0.95. Its step size and ε decay over the budget, so a shorter budget is
    # another run: at 40k steps (the entry's comment: 4 of 5 seeds) seed 4 is optimal from
    # 24k (its replay buffer never fills, so its 60,000 slots change nothing). The untrained
    # table is not optimal (it stays put in s1): the verdict is learned
    r = compare(THREE, algo="dqn", gamma=0.95, seed=4, timesteps=40_000)
    assert not r.curve[0]["optimal"] and r.metrics["reached_optimum"], r.metrics
    assert r.steps_to_optimal == 24_000
    Q = r.judgement.arrays["Q_hat"]
    assert Q[1, 2] > Q[1, 0]  # s1: through the fire (Q* 1.1798 against 1.1208)


@pytest.mark.slow
def test_the_shipped_ppo_entry_learns_the_mdp_with_every_action_sampled():
    # seed 1 at γ = 0.9, optimal from 12k steps of its 100k. The step size, clip range and
    # entropy bonus are constant, so a shorter budget trains the same first updates:
    # 27 rollouts of 8 x 64 steps end with the policy the full run judged at step 14,000
    entry = load_hyperparams("ppo", THREE)
    assert not any(isinstance(entry[k], str) for k in ("learning_rate", "clip_range"))
    r = compare(THREE, algo="ppo", seed=1, timesteps=27 * 8 * 64, eval_freq=2000)
    assert not r.curve[0]["optimal"] and r.metrics["reached_optimum"], r.metrics
    probs = r.judgement.arrays["probs"]
    assert probs[1, 0] + probs[1, 1] > probs[1, 2]  # s1: stays put (a1 stays too, unmasked)


# ------------------------------------------------------------------ RobotRoom (issue 20)


@pytest.mark.parametrize(("algo", "budget"), [("dqn", 60_000), ("ppo", 500_000)])
def test_the_robot_room_entries_start_anywhere_and_keep_the_rooms_units(algo, budget):
    from baselines.sb3 import _wrappers, reward_scale
    from baselines.wrappers import ExploringStarts, ScaleReward

    entry = load_hyperparams(algo, ROOM)
    assert entry["n_timesteps"] == budget and entry["gamma"] == 1.0
    classes = [cls for cls, _ in _wrappers(entry["env_wrapper"])]
    assert classes[0] is ExploringStarts  # first, so the starts are the room's states
    assert classes[1:] == ([ScaleReward] if algo == "dqn" else [])
    assert reward_scale(entry) == (0.25 if algo == "dqn" else 1.0)  # the starts scale nothing


def test_the_deep_sweep_runs_the_robot_room_entries_and_sb3s_defaults(sweep):
    runs = Counter((r.env_id, r.algo, _shipped(r)) for r in sweep.runs if r.env_id == ROOM)
    assert runs == {(ROOM, "dqn", True): 5, (ROOM, "ppo", True): 5,
                    (ROOM, "dqn", False): 5, (ROOM, "ppo", False): 5}  # fmt: skip


def test_the_robot_room_agents_envs_start_in_every_non_terminal_state():
    """The shipped entries reach SB3's env copies: the agent's vector env, reset over and
    over, starts in every non-terminal state of the room and never in an exit (the room
    itself always starts in one state)."""
    import numpy as np

    from baselines.sb3 import make_agent

    for algo in ("dqn", "ppo"):
        agent = make_agent(algo, ROOM, gamma=1.0, seed=0, hyperparams=load_hyperparams(algo, ROOM))
        venv = agent.get_env()
        model = venv.envs[0].unwrapped.model
        seen = set()
        for _ in range(60 if algo == "ppo" else 400):  # PPO: 32 copies a reset
            seen |= {int(s) for s in np.ravel(venv.reset())}
        assert seen == set(np.flatnonzero(~model.terminal).tolist()), (algo, seen)
        venv.close()


# ------------------------------------------------------------------ TicTacToe (issue 20)
TTT = "RLBasics/TicTacToe-v0"


def test_the_deep_sweep_runs_tic_tac_toe_with_dqn_and_maskable_ppo_and_sb3s_dqn(sweep):
    runs = Counter((r.algo, _shipped(r)) for r in sweep.runs if r.env_id == TTT)
    assert runs == {("dqn", True): 5, ("maskable-ppo", True): 5, ("dqn", False): 5}
    entry = load_hyperparams("dqn", TTT)
    assert entry["n_timesteps"] == 400_000 and entry["buffer_size"] >= entry["n_timesteps"]
    assert plan_run(TTT, algo="dqn").entry == {**entry, "gamma": 1.0}
