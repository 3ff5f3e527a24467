"""The lectures' tabular learners on every tabular env, judged exactly: the README's table.

    python benchmarks/bench_tabular.py [--seeds 0 1 2] [--steps 100000] [--envs ...]

Each env x learner x seed runs ``baselines.compare`` with the learner's defaults (no
hyperparameter file) for ``--steps`` environment steps, and the table reports how many seeds
end at the truth (control: greedy policy optimal everywhere and normalised score >= 0.99;
prediction of the uniform random policy: every value within 1% of max |v_π|), the mean
final normalised score, the mean final max value error, and the learner's speed as a ratio
to a bare loop of random ``env.step`` calls through the same ``gym.make`` env in this process.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import rl_envs
from baselines import compare
from baselines.tabular import LEARNERS, PREDICTION
from rl_envs.envs import TabularEnv


def bare_steps_per_second(env_id: str, steps: int = 50_000) -> float:
    """Random actions through ``gym.make``: the cheapest possible experience."""
    env = gym.make(env_id)
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(env.action_space.n, size=steps).tolist()
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=100_000)
    tabular = [i for i in rl_envs.ENV_IDS if isinstance(gym.make(i).unwrapped, TabularEnv)]
    parser.add_argument("--envs", nargs="+", default=tabular)
    parser.add_argument("--algos", nargs="+", default=list(LEARNERS))
    args = parser.parse_args()
    print(f"{args.steps} steps, seeds {args.seeds}, each learner's defaults\n")
    print("| env | learner | at truth | score | max value error | speed vs bare env.step |")
    print("|---|---|---|---|---|---|")
    for env_id in args.envs:
        bare = bare_steps_per_second(env_id)
        has_afterstates = hasattr(gym.make(env_id).unwrapped, "afterstate")
        for algo in args.algos:
            if algo == "afterstate-td" and not has_afterstates:
                continue  # the deck's tic-tac-toe learner needs afterstates
            hits, scores, errors, rates = 0, [], [], []
            for seed in args.seeds:
                r = compare(env_id, algo=algo, seed=seed, timesteps=args.steps)
                hits += bool(r.curve[-1]["optimal"])
                if r.metrics["normalized_score"] is not None:
                    scores.append(r.metrics["normalized_score"])
                errors.append(r.metrics["value_error_max"])
                rates.append(r.timesteps_trained / r.wall_seconds)
            score = "—" if algo in PREDICTION else f"{np.mean(scores):.4f}"
            print(
                f"| {env_id.split('/')[1]} | {algo} | {hits}/{len(args.seeds)} | {score} | "
                f"{np.mean(errors):.3g} | {np.mean(rates) / bare:.2f}x |",
                flush=True,
            )


if __name__ == "__main__":
    main()
