"""The 10-armed testbed (2000 runs x 1000 steps of ε-greedy, ε = 0.1) against two loops
run in the same process:

    python benchmarks/bench_bandit.py [--runs 2000] [--loop-runs 2000]

1. ``run_testbed``: all runs advance together with array operations.
2. A per-run, per-step loop that calls numpy for every choice, in the style of the book's
   reference code (``np.argmax``/``np.where`` over the estimates, a ``Generator`` draw per
   random number).
3. The same loop over plain Python lists and ``random``.

The loops are the baselines: the script prints their time over ours. With ``--loop-runs``
below ``--runs`` the loops run fewer tasks and their time is scaled up per pull (each run
costs the same). This machine is noisy: ``run_testbed`` is timed best-of-5, the loops once.
"""

from __future__ import annotations

import argparse
import random
import time

import numpy as np

from baselines.bandits import run_testbed


def numpy_loop(runs: int, steps: int, epsilon: float, seed: int = 0, k: int = 10) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rewards = np.zeros((runs, steps))
    for r in range(runs):
        q_true = rng.standard_normal(k)
        q_est = np.zeros(k)
        counts = np.zeros(k)
        for t in range(steps):
            if rng.random() < epsilon:
                a = rng.integers(k)
            else:
                a = rng.choice(np.flatnonzero(q_est == np.max(q_est)))
            reward = q_true[a] + rng.standard_normal()
            counts[a] += 1
            q_est[a] += (reward - q_est[a]) / counts[a]
            rewards[r, t] = reward
    return rewards.mean(axis=0)


def python_loop(runs: int, steps: int, epsilon: float, seed: int = 0, k: int = 10) -> list:
    rand = random.Random(seed)
    totals = [0.0] * steps
    arms = range(k)
    for _ in range(runs):
        q_true = [rand.gauss(0.0, 1.0) for _ in arms]
        q_est = [0.0] * k
        counts = [0] * k
        for t in range(steps):
            if rand.random() < epsilon:
                a = rand.randrange(k)
            else:
                top = max(q_est)
                a = rand.choice([i for i in arms if q_est[i] == top])
            reward = q_true[a] + rand.gauss(0.0, 1.0)
            counts[a] += 1
            q_est[a] += (reward - q_est[a]) / counts[a]
            totals[t] += reward
    return [x / runs for x in totals]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=2000)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--loop-runs", type=int, default=None, help="runs for the loops")
    args = parser.parse_args(argv)
    runs, steps, eps = args.runs, args.steps, 0.1
    loop_runs = args.loop_runs or runs

    ours = []
    for _ in range(5):
        start = time.perf_counter()
        result = run_testbed("epsilon-greedy", runs=runs, steps=steps, seed=0, epsilon=eps)
        ours.append(time.perf_counter() - start)
    t_ours = min(ours)

    timings = {}
    for name, loop in (("numpy per-run loop", numpy_loop), ("python lists loop", python_loop)):
        start = time.perf_counter()
        curve = np.asarray(loop(loop_runs, steps, eps))
        timings[name] = (time.perf_counter() - start) * runs / loop_runs
        # a sanity check that the loops do the same job: the late average rewards agree
        # within 4 task-level standard errors (a task's late average varies with sd < 1)
        late = result.average_reward[-200:].mean(), curve[-200:].mean()
        assert abs(late[0] - late[1]) < 4 / np.sqrt(min(runs, loop_runs)), (name, late)

    print(f"ε-greedy (ε = {eps}) testbed, {runs} runs x {steps} steps")
    print(f"  {'run_testbed (vectorised)':28s} {t_ours:8.3f} s")
    for name, t in timings.items():
        scaled = "" if loop_runs == runs else f" (scaled from {loop_runs} runs)"
        print(f"  {name:28s} {t:8.3f} s   {t / t_ours:7.1f}x slower{scaled}")


if __name__ == "__main__":
    main()
