"""sb3-contrib's MaskablePPO and QR-DQN as ``compare`` learners, judged like PPO and DQN.

MaskablePPO samples from, and is read out on, the available actions only (the env's
``action_masks()``); QR-DQN's Q̂ is the mean of its quantiles. Networks with
``net_arch=[]`` are one linear layer on SB3's one-hot observation, so their weights are a
table: set them to known values and read them back.
"""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch

import rl_envs
from baselines import compare
from baselines.algos import ALGOS, CONTRIB_NAMES, MASKED_NAMES, SB3_NAMES
from baselines.plan import hyperparameter_names, masked_env_ids, plan_run
from baselines.sb3 import CONTRIB_ALGOS, SB3_ALGOS, algo_class, make_agent, read_tabular
from baselines.truth import TabularTruth

THREE = "RLBasics/ThreeStateMDP-v0"
TTT = "RLBasics/TicTacToe-v0"
#: one MaskablePPO rollout of 4 x 64 steps, a linear actor and critic
TINY_PPO = {"n_envs": 4, "n_steps": 64, "batch_size": 128, "n_epochs": 2,
            "policy_kwargs": "dict(net_arch=[])"}  # fmt: skip
#: QR-DQN past its learning_starts, with few quantiles
TINY_QR = {"learning_starts": 100, "policy_kwargs": "dict(net_arch=[], n_quantiles=8)"}


def _set_linear(layer, table):
    """Make ``layer(one_hot(s)) == table[s]`` for every state s."""
    with torch.no_grad():
        layer.weight.copy_(torch.tensor(np.array(table).T, dtype=torch.float32))
        layer.bias.zero_()


def test_the_registry_names_sb3_contribs_learners():
    assert CONTRIB_NAMES == ("maskable-ppo", "qrdqn")
    assert tuple(SB3_ALGOS) + tuple(CONTRIB_ALGOS) == SB3_NAMES
    assert set(CONTRIB_NAMES) <= set(ALGOS) and set(MASKED_NAMES) <= set(CONTRIB_NAMES)
    from sb3_contrib import QRDQN, MaskablePPO

    assert algo_class("maskable-ppo") is MaskablePPO and algo_class("qrdqn") is QRDQN
    with pytest.raises(ValueError, match=r"algo must be one of \['dqn', .*'qrdqn'\], got 'sac'"):
        algo_class("sac")


@pytest.mark.parametrize("module", ["rl_envs", "baselines", "baselines.plan", "baselines.sb3"])
def test_importing_the_package_does_not_import_sb3_contrib(module):
    code = f"import sys, {module}\nprint('sb3_contrib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_their_hyperparameters_are_their_constructors():
    ppo, masked = hyperparameter_names("ppo"), hyperparameter_names("maskable-ppo")
    assert "use_sde" in ppo and "use_sde" not in masked  # MaskablePPO has no gSDE
    assert {"n_quantiles"} & hyperparameter_names("qrdqn") == set()  # a policy_kwargs key
    assert {"target_update_interval", "exploration_fraction"} <= hyperparameter_names("qrdqn")
    with pytest.raises(ValueError, match=r"maskable-ppo has no hyperparameter\(s\) \['use_sde'\]"):
        plan_run(THREE, algo="maskable-ppo", hyperparams={"use_sde": True})


# ------------------------------------------------------------------ exact read-out
def test_maskable_ppo_is_read_on_the_available_actions_only():
    env = gym.make(THREE)
    mask = np.asarray(env.unwrapped.model.action_mask)  # s1: no a1; s2: a1 only
    agent = make_agent(
        "maskable-ppo", THREE, gamma=0.95, seed=0,
        hyperparams={"n_steps": 64, "batch_size": 64,
                     "policy_kwargs": "dict(net_arch=dict(pi=[], vf=[]))"},
    )  # fmt: skip
    logits = np.log([[0.5, 0.3, 0.2], [0.1, 0.6, 0.3], [0.2, 0.2, 0.6]])
    V = np.array([1.5, -2.0, 7.25])
    _set_linear(agent.policy.action_net, logits)
    _set_linear(agent.policy.value_net, V[:, None])
    learned = read_tabular(agent, 3, action_mask=mask)
    # the masked softmax: s1's largest logit (a1, masked) gets nothing, s2 is a1 for sure
    expected = np.array([[0.5, 0.3, 0.2], [0.25, 0.0, 0.75], [0.0, 1.0, 0.0]])
    np.testing.assert_allclose(learned.probs, expected, rtol=1e-6, atol=0)
    assert (learned.probs[~mask] == 0).all()
    np.testing.assert_allclose(learned.V, V, rtol=1e-6)
    # what MaskablePPO itself predicts with the env's mask is the read-out's argmax
    for s in range(3):
        action, _ = agent.predict(s, deterministic=True, action_masks=mask[s].copy())
        assert int(action) == int(np.argmax(learned.probs[s]))
    # without the mask (a plain PPO reading) s1 would put 0.6 on the unavailable a1
    unmasked = read_tabular(agent, 3)
    assert unmasked.probs[1, 1] == pytest.approx(0.6, rel=1e-6)
    agent.get_env().close()


def test_qrdqn_q_is_the_mean_of_its_quantiles():
    env_id = "RLBasics/RecyclingRobot-v0"
    agent = make_agent(
        "qrdqn", env_id, gamma=0.9, seed=0,
        hyperparams={"learning_starts": 10**6,
                     "policy_kwargs": "dict(net_arch=[], n_quantiles=4)"},
    )  # fmt: skip
    truth = TabularTruth.from_env(gym.make(env_id))
    Q = np.where(np.isfinite(truth.solution.Q), truth.solution.Q, -5.0)  # (2, 3); masked: -5
    # quantile k of (s, a) is Q[s, a] + offsets[k]; offsets average 0 but not their median
    # or their ends, so only the mean gives Q back
    offsets = np.array([-3.0, -1.0, 0.5, 3.5])
    net = agent.quantile_net.quantile_net[0]  # outputs (quantiles x actions), quantile-major
    _set_linear(net, (Q[:, None, :] + offsets[None, :, None]).reshape(2, -1))
    learned = read_tabular(agent, 2)
    np.testing.assert_allclose(learned.Q, Q, rtol=1e-6)
    q_values = agent.policy.quantile_net(agent.policy.obs_to_tensor(np.arange(2))[0])
    np.testing.assert_allclose(q_values.mean(dim=1).detach().numpy(), Q, rtol=1e-6)
    j = truth.judge(learned)
    assert j.metrics["policy_agreement"] == 1.0 and j.metrics["q_error_max"] < 1e-4
    agent.get_env().close()


# ------------------------------------------------------------------ compare
def _masked_mass(result, env_id):
    mask = np.asarray(gym.make(env_id).unwrapped.model.action_mask)
    terminal = np.asarray(gym.make(env_id).unwrapped.model.terminal)
    probs = result.judgement.arrays["probs"]
    return float(probs[~terminal[:, None] & ~mask].sum())


@pytest.mark.parametrize(("env_id", "gamma", "eval_freq"), [(THREE, 0.95, 64), (TTT, None, 256)])
def test_maskable_ppo_in_compare_is_judged_like_ppo_and_never_plays_a_masked_action(
    env_id, gamma, eval_freq
):
    r = compare(env_id, algo="maskable-ppo", timesteps=256, gamma=gamma,
                hyperparams=TINY_PPO, eval_freq=eval_freq)  # fmt: skip
    m = r.metrics
    for key in ("policy_agreement", "normalized_score", "normalized_score_stochastic",
                "value_error_max", "reached_optimum"):  # fmt: skip
        assert m[key] is not None, key
    assert 0.0 <= m["policy_agreement"] <= 1.0
    assert r.algo == "maskable-ppo" and r.timesteps_trained == 256
    assert r.curve[0]["timesteps"] == 0 and r.curve[-1]["timesteps"] == 256
    # the judged policy is the one MaskablePPO executes: nothing on unavailable actions
    assert _masked_mass(r, env_id) == 0.0
    if env_id == TTT:  # an unmasked read-out plays occupied cells with some probability
        ppo = compare(env_id, algo="ppo", timesteps=256, hyperparams=TINY_PPO,
                      eval_freq=eval_freq)  # fmt: skip
        assert _masked_mass(ppo, env_id) > 1.0


class _Forfeits:
    """Counts tic-tac-toe games lost by an illegal move (the forfeit state reached)."""

    def __init__(self, agent, forfeit):
        from stable_baselines3.common.callbacks import BaseCallback

        outer = self

        class Callback(BaseCallback):
            def _on_step(self):
                for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                    if done and int(info["terminal_observation"]) == forfeit:
                        outer.count += 1
                return True

        self.count = 0
        self.callback = Callback()


@pytest.mark.parametrize(("algo", "forfeits"), [("maskable-ppo", False), ("ppo", True)])
def test_training_respects_the_mask(algo, forfeits):
    env = gym.make(TTT)
    forfeit = env.unwrapped.model.n_states - 1  # the last state: an illegal move was played
    hp = {k: v for k, v in TINY_PPO.items() if k != "n_epochs"}
    agent = make_agent(algo, TTT, gamma=1.0, seed=0, hyperparams=hp)
    counter = _Forfeits(agent, forfeit)
    agent.learn(total_timesteps=512, callback=counter.callback)
    assert (counter.count > 0) == forfeits, counter.count
    agent.get_env().close()


@pytest.mark.parametrize(("env_id", "gamma"), [(THREE, 0.95), (TTT, None)])
def test_qrdqn_in_compare_is_judged_like_dqn(env_id, gamma):
    r = compare(env_id, algo="qrdqn", timesteps=300, gamma=gamma, hyperparams=TINY_QR,
                eval_freq=300)  # fmt: skip
    m = r.metrics
    for key in ("policy_agreement", "normalized_score", "q_error_max", "value_error_max"):
        assert m[key] is not None, key
    assert "normalized_score_stochastic" not in m  # a value-based learner: no actor
    assert r.judgement.arrays["Q_hat"].shape == gym.make(env_id).unwrapped.model.action_mask.shape
    assert [c["timesteps"] for c in r.curve] == [0, 300]


def test_maskable_ppo_on_an_env_whose_actions_are_all_available_is_ppo():
    # every RLBasics tabular env gives action_masks(); on GridWorld it is all true
    r = compare("RLBasics/GridWorld-v0", algo="maskable-ppo", timesteps=256,
                hyperparams=TINY_PPO, eval_freq=256)  # fmt: skip
    assert (r.judgement.arrays["probs"] > 0).all()
    assert r.metrics["normalized_score_stochastic"] is not None


# ------------------------------------------------------------------ refused
def test_the_envs_with_state_dependent_action_sets():
    assert masked_env_ids() == [
        "RLBasics/RecyclingRobot-v0", "RLBasics/ThreeStateMDP-v0", "RLBasics/TicTacToe-v0",
    ]  # fmt: skip
    for env_id in rl_envs.ENV_IDS:
        base = gym.make(env_id).unwrapped
        assert callable(getattr(base, "action_masks", None)) == hasattr(base, "model")


@pytest.mark.parametrize(
    ("env_id", "gamma"),
    [("FrozenLake-v1", 0.9), ("RLBasics/KArmedBandit-v0", None),
     ("RLBasics/LinearQuadratic-v0", None)],
)  # fmt: skip
def test_maskable_ppo_on_an_env_without_masks_is_refused_naming_the_envs_with_masks(env_id, gamma):
    expected = (
        rf"^maskable-ppo needs an env that gives its available actions \(action_masks\(\), "
        rf"which sb3-contrib reads\); {env_id} has none \(use ppo there\)\. .* depend on the "
        r"state on RLBasics/RecyclingRobot-v0, RLBasics/ThreeStateMDP-v0, "
        r"RLBasics/TicTacToe-v0 \(all actions available on the others\)$"
    )
    with pytest.raises(ValueError, match=expected):
        compare(env_id, algo="maskable-ppo", timesteps=10, gamma=gamma)


def test_qrdqn_needs_discrete_actions_and_tabular_learners_point_to_what_works():
    with pytest.raises(ValueError, match=r"^qrdqn needs Discrete actions; .* \(use ppo or a2c\)"):
        compare("RLBasics/LinearQuadratic-v0", algo="qrdqn", timesteps=10)
    with pytest.raises(ValueError, match=r"\(use ppo or a2c there\)$"):
        compare("RLBasics/LinearQuadratic-v0", algo="sarsa", timesteps=10)
    with pytest.raises(ValueError, match=r"\(use dqn or ppo or a2c or qrdqn there\)$"):
        compare("RLBasics/KArmedBandit-v0", algo="sarsa", timesteps=10)


# ------------------------------------------------------------------ sweeps
def test_a_sweep_runs_the_new_learners(tmp_path):
    from baselines.sweep import Store, parse_sweep, run_sweep

    text = f"""\
seeds = 1
envs = ["{THREE}"]
algos = ["maskable-ppo", "qrdqn"]
timesteps = 256
env_kwargs = {{ gamma = 0.95 }}

[hyperparams.maskable-ppo]
n_envs = 4
n_steps = 64
batch_size = 128

[hyperparams.qrdqn]
learning_starts = 100
"""
    sweep = parse_sweep(text, source="s.toml")
    assert sorted(r.algo for r in sweep.runs) == ["maskable-ppo", "qrdqn"]
    outcome = run_sweep(sweep, tmp_path / "s", workers=1, progress=False)
    assert (len(outcome.ok), outcome.failed) == (2, [])
    rows = Store(tmp_path / "s").rows()
    assert {r["algo"] for r in rows} == {"maskable-ppo", "qrdqn"}
    assert all(r["gamma"] == 0.95 and r["policy_agreement"] is not None for r in rows)
    from baselines.sweep import SweepError

    refused = r"^s.toml:10: maskable-ppo has no hyperparameter 'use_sde'"
    with pytest.raises(SweepError, match=refused):
        parse_sweep(text.replace("batch_size = 128", "use_sde = true"), source="s.toml")


# ------------------------------------------------------------------ shipped entries
@pytest.mark.slow
def test_the_shipped_maskable_ppo_entry_goes_through_the_fire():
    # seed 1 of the shipped ThreeStateMDP entry at γ = 0.95, optimal from 56k of its 100k
    # steps (docs/guides/sb3.md). Its step size, clip range and entropy bonus are constant,
    # so a 60k budget runs the first 60k steps of the full run exactly, in 60% of its time
    from baselines.config import load_hyperparams

    entry = load_hyperparams("maskable-ppo", THREE)
    assert not any(isinstance(entry[k], str) for k in ("learning_rate", "clip_range"))
    r = compare(THREE, algo="maskable-ppo", gamma=0.95, seed=1, timesteps=60_000,
                eval_freq=6000)  # fmt: skip
    m = r.metrics
    assert m["reached_optimum"], m
    assert m["policy_agreement"] == 1.0 and m["normalized_score"] == pytest.approx(1.0)
    assert m["normalized_score_stochastic"] >= 0.99
    probs = r.judgement.arrays["probs"]
    assert probs[1, 2] > 0.5 and probs[1, 1] == 0.0  # s1: through the fire; a1 is masked
