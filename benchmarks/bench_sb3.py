"""Shipped SB3 hyperparameters vs SB3's defaults, judged exactly: the README's table.

    python benchmarks/bench_sb3.py [--seeds 0 1 2] [--workers 2] [--envs ...] [--algos ...]

Every env x algo x seed runs ``baselines.compare`` twice at the shipped budget: with the
shipped rl-zoo3 entry and with SB3's defaults (γ set to the env's). It prints a Markdown
table: how many seeds end at the optimum (greedy policy optimal in every state, normalised
score >= 0.99), the first evaluated step at which the policy was optimal, the final exact
normalised score, and wall time. Runs go through a process pool, one torch thread each.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import gymnasium as gym

import rl_envs
from rl_envs.envs import TabularEnv


def run(job: tuple[str, str, int, str, int | None]) -> dict:
    from baselines import compare

    env_id, algo, seed, which, cap = job
    hp = None if which == "shipped" else "defaults"
    budget = None
    if which == "defaults" and cap is not None:
        from baselines.sb3 import load_hyperparams

        budget = min(cap, int(load_hyperparams(algo, env_id)["n_timesteps"]))
    result = compare(env_id, algo=algo, seed=seed, hyperparams=hp, timesteps=budget)
    m = result.metrics
    return {
        "env_id": env_id,
        "algo": algo,
        "seed": seed,
        "which": which,
        "timesteps": result.timesteps,
        "steps_to_optimal": result.steps_to_optimal,
        "policy_agreement": m["policy_agreement"],
        "normalized_score": m["normalized_score"],
        "value_error_max": m["value_error_max"],
        "wall_seconds": result.wall_seconds,
        "optimal": m["policy_agreement"] == 1.0 and m["normalized_score"] >= 0.99,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--workers", type=int, default=2)
    tabular = [i for i in rl_envs.ENV_IDS if isinstance(gym.make(i).unwrapped, TabularEnv)]
    parser.add_argument("--envs", nargs="+", default=tabular)
    parser.add_argument("--algos", nargs="+", default=["dqn", "ppo"])
    parser.add_argument("--which", nargs="+", default=["shipped", "defaults"])
    parser.add_argument(
        "--defaults-cap",
        type=int,
        default=None,
        help="cap the budget of SB3-default runs (they can be slow)",
    )
    args = parser.parse_args()
    jobs = [
        (e, a, s, w, args.defaults_cap)
        for e in args.envs
        for a in args.algos
        for w in args.which
        for s in args.seeds
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run, jobs))
    print(
        "| env | algo | hyperparameters | budget | seeds at optimum | steps to optimal "
        "| final score | value error max | wall s |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for e in args.envs:
        for a in args.algos:
            for w in args.which:
                group = [r for r in rows if (r["env_id"], r["algo"], r["which"]) == (e, a, w)]
                reached = sum(r["optimal"] for r in group)
                steps = ", ".join(
                    "never"
                    if r["steps_to_optimal"] is None
                    else f"{r['steps_to_optimal'] / 1000:.3g}k"
                    for r in group
                )
                scores = ", ".join(f"{r['normalized_score']:.3f}" for r in group)
                errors = ", ".join(f"{r['value_error_max']:.3g}" for r in group)
                wall = ", ".join(f"{r['wall_seconds']:.0f}" for r in group)
                print(
                    f"| {e.split('/')[1]} | {a} | {w} | {group[0]['timesteps'] / 1000:.0f}k "
                    f"| {reached}/{len(group)} | {steps} | {scores} | {errors} | {wall} |"
                )


if __name__ == "__main__":
    main()
