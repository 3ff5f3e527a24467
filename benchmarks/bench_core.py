"""Benchmarks of the tabular core, each as a ratio against a baseline run in the same process.

    python benchmarks/bench_core.py

0. What ``import rl_envs`` adds to ``import gymnasium`` (fresh interpreters, best of 7).
1. ``env.step`` of every RLBasics env against gymnasium's ``FrozenLake-v1``: same
   ``gymnasium.make`` wrapper stack, same Python loop, same number of steps.
2. Our solvers against a plain Python value iteration over the same model (loops over
   states and actions, as the textbook pseudocode), on every lecture env.

This machine is noisy: each timing is the best of several repeats, and only ratios measured
in one run are comparable.
"""

from __future__ import annotations

import subprocess
import sys
import time
import timeit

import gymnasium as gym
import numpy as np

import rl_envs
from rl_envs.envs.base import TabularEnv
from rl_envs.solvers import policy_evaluation, policy_iteration, value_iteration


def steps_per_second(env_id: str, n: int = 20_000, repeats: int = 5) -> float:
    env = gym.make(env_id)
    actions = np.random.default_rng(0).integers(0, env.action_space.n, n).tolist()

    def run() -> None:
        env.reset(seed=0)
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()

    return n / min(timeit.repeat(run, number=1, repeat=repeats))


def naive_value_iteration(model: rl_envs.TabularModel, gamma: float, tol: float = 1e-10):
    """The textbook pseudocode, synchronous, in plain Python over each pair's successors
    (lists of (t, p, r), as gymnasium's toy_text ``P`` tables hold them): the baseline."""
    S, A = model.n_states, model.n_actions
    mask = model.action_mask.tolist()
    succ = [
        [list(zip(*(x.tolist() for x in model.successors(s, a)), strict=True)) for a in range(A)]
        for s in range(S)
    ]
    terminal = model.terminal.tolist()
    V = [0.0] * S
    while True:
        new = [
            0.0
            if terminal[s]
            else max(
                sum(p * (r + gamma * V[t]) for t, p, r in succ[s][a])
                for a in range(A)
                if mask[s][a]
            )
            for s in range(S)
        ]
        delta = max(abs(x - y) for x, y in zip(new, V, strict=True))
        V = new
        if delta < tol:
            return V


def best_time(fn, repeats: int = 5) -> float:
    number, _ = timeit.Timer(fn).autorange()
    return min(timeit.repeat(fn, number=number, repeat=repeats)) / number


def import_ms(code: str, repeats: int = 7) -> float:
    """Best wall time of a fresh interpreter running ``code``, minus an empty one's."""

    def run(c: str) -> float:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", c], check=True)
        return time.perf_counter() - start

    return 1e3 * (min(run(code) for _ in range(repeats)) - min(run("") for _ in range(repeats)))


def main() -> None:
    base_ms = import_ms("import gymnasium")
    ours_ms = import_ms("import gymnasium, rl_envs")
    print(
        f"import: gymnasium {base_ms:.0f} ms; gymnasium + rl_envs {ours_ms:.0f} ms "
        f"(rl_envs adds {ours_ms - base_ms:.0f} ms)\n"
    )
    print("env.step throughput (gym.make wrapper stack, random actions)")
    base = steps_per_second("FrozenLake-v1")
    print(f"  {'FrozenLake-v1 (baseline)':<28} {base:>10,.0f} steps/s   1.00x")
    discrete = [i for i in rl_envs.ENV_IDS if hasattr(gym.make(i).action_space, "n")]
    for env_id in discrete:
        rate = steps_per_second(env_id)
        print(f"  {env_id:<28} {rate:>10,.0f} steps/s   {rate / base:.2f}x")

    print("\nsolvers vs plain-Python value iteration (same model, same tolerance)")
    tabular = [i for i in rl_envs.ENV_IDS if isinstance(gym.make(i).unwrapped, TabularEnv)]
    for env_id in tabular:
        env = gym.make(env_id).unwrapped
        m, g = env.model, env.gamma
        uniform = m.action_mask / m.action_mask.sum(axis=1, keepdims=True)
        naive = best_time(lambda m=m, g=g: naive_value_iteration(m, g), repeats=3)
        rows = {
            "value_iteration": best_time(lambda m=m, g=g: value_iteration(m, gamma=g)),
            "policy_iteration": best_time(lambda m=m, g=g: policy_iteration(m, gamma=g)),
            "policy_evaluation": best_time(
                lambda m=m, g=g, u=uniform: policy_evaluation(m, u, gamma=g)
            ),
        }
        cells = "  ".join(f"{k} {v * 1e3:.2f} ms ({naive / v:.0f}x)" for k, v in rows.items())
        print(f"  {env_id:<28} naive VI {naive * 1e3:.1f} ms  {cells}")


if __name__ == "__main__":
    main()
