"""Many seeds in one pass against a loop of single runs: the batched tabular learners.

    python benchmarks/bench_batched.py [--seeds 64 256] [--steps 100000] [--loop-seeds 4]

For each env, learner and number of seeds N: ``baselines.batched.batched_runs`` (N seeds in
lockstep on the native vector env, each judged exactly every ``eval_freq`` steps, as
``compare`` judges a run) against ``compare`` called once per seed in a loop, in this process,
interleaved (the loop, then the batch, for each row: this machine is shared and noisy). The
loop's time is measured on ``--loop-seeds`` of the seeds and scaled to N (every single run
costs the same up to noise: the same budget on the same env; ``--loop-seeds N`` times them
all). Both return the same numbers for the same seeds (tests/test_batched.py checks
every seed's result bit for bit), so the ratio is time against time for the same work.
``--no-judge`` times the learners alone (no callback), loop against batch. ``--engine``:
the batch's engine (``auto``: the numba kernels of baselines/kernels.py where a learner has
one and numba is installed, else the numpy lockstep; ``numpy``: the lockstep always). A
kernel is compiled (or loaded from numba's cache) once, before the timing.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from baselines import compare
from baselines.batched import ENGINES, batched_learn, batched_runs
from baselines.tabular import LEARNERS


def loop_seconds(env_id: str, algo: str, seeds: list[int], steps: int, judge: bool) -> float:
    """Seconds per seed of single runs, one after another."""
    start = time.perf_counter()
    for seed in seeds:
        if judge:
            compare(env_id, algo=algo, seed=seed, timesteps=steps)
        else:
            LEARNERS[algo](gym.make(env_id), steps=steps, rng=np.random.default_rng(seed))
    return (time.perf_counter() - start) / len(seeds)


def batch_seconds(
    env_id: str, algo: str, seeds: list[int], steps: int, judge: bool, engine: str
) -> float:
    start = time.perf_counter()
    if judge:
        batched_runs(env_id, algo, seeds, timesteps=steps, engine=engine)
    else:
        batched_learn(env_id, algo, seeds, steps=steps, engine=engine)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--loop-seeds", type=int, default=4)
    parser.add_argument(
        "--envs",
        nargs="+",
        default=["RLBasics/GridWorld-v0", "RLBasics/CliffRoom-v0", "RLBasics/RobotRoom-v0"],
    )
    parser.add_argument("--algos", nargs="+", default=["q-learning", "sarsa"])
    parser.add_argument("--no-judge", action="store_true", help="time the learners alone")
    parser.add_argument("--engine", choices=ENGINES, default="auto")
    args = parser.parse_args()
    judge = not args.no_judge
    what = "judged exactly every 1/50 of the budget" if judge else "learners alone"
    print(
        f"{args.steps} steps per seed, {what}; loop timed on {args.loop_seeds} seeds; "
        f"batch engine {args.engine}\n"
    )
    for algo in args.algos:  # compile (or load) the kernels outside the timing
        batched_learn(args.envs[0], algo, [0], steps=10, engine=args.engine)
    print("| env | learner | seeds | loop s/seed | batch s | batch env-steps/s | ratio |")
    print("|---|---|---|---|---|---|---|")
    for env_id in args.envs:
        for algo in args.algos:
            for n in args.seeds:
                seeds = list(range(n))
                per_seed = loop_seconds(env_id, algo, seeds[: args.loop_seeds], args.steps, judge)
                batch = batch_seconds(env_id, algo, seeds, args.steps, judge, args.engine)
                print(
                    f"| {env_id.split('/')[1]} | {algo} | {n} | {per_seed:.2f} | {batch:.2f} | "
                    f"{n * args.steps / batch:,.0f} | {n * per_seed / batch:.1f}x |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
