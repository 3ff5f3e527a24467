"""The batched vector envs against gymnasium's SyncVectorEnv over the same env.

    python benchmarks/bench_vector.py

Env-steps per second (copies × vector steps / seconds, random actions drawn beforehand):
the best chunk of about 20 ms (as long for both sides, so that neither dodges the
machine's hiccups more easily), over 5 interleaved rounds of 0.3 s each: the shared
machine's speed moves by 2× within seconds, and the best chunk is what each side does when
left alone. Both vector envs are made by ``gymnasium.make_vec`` in this process:
``vectorization_mode="sync"`` (a Python loop over ``gym.make`` copies, the baseline) and
``"vector_entry_point"`` (ours). Both return the same numbers for the same seeds
(``tests/test_vector.py``).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import rl_envs


def env_steps_per_second(
    env_id: str, n: int, mode: str, seconds: float = 1.0, chunk_seconds: float = 0.02
) -> float:
    """The best rate of a chunk of vector steps lasting about ``chunk_seconds``, within
    ``seconds`` (the first chunk, of 4,096 env-steps, sets the chunks' length)."""
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode)
    envs.reset(seed=0)
    k = int(envs.single_action_space.n)
    actions = np.random.default_rng(0).integers(0, k, (max(1, 4096 // n), n))
    best, start = 0.0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        t0 = time.perf_counter()
        for a in actions:
            envs.step(a)
        rate = actions.size / (time.perf_counter() - t0)
        best = max(best, rate)
        steps = max(1, round(chunk_seconds * rate / n))
        if steps != len(actions):
            actions = np.random.default_rng(len(actions)).integers(0, k, (steps, n))
    envs.close()
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, nargs="+", default=[8, 64, 256])
    vectorised = [i for i in rl_envs.ENV_IDS if gym.spec(i).vector_entry_point is not None]
    parser.add_argument("--envs", nargs="+", default=vectorised)
    args = parser.parse_args()
    print("| env | copies | SyncVectorEnv env-steps/s | ours env-steps/s | ratio |")
    print("|---|---|---|---|---|")
    for env_id in args.envs:
        for n in args.copies:
            sync = ours = 0.0
            for _ in range(5):  # interleaved: this machine is noisy
                sync = max(sync, env_steps_per_second(env_id, n, "sync", 0.3))
                ours = max(ours, env_steps_per_second(env_id, n, "vector_entry_point", 0.3))
            name = env_id.split("/")[1]
            print(f"| {name} | {n} | {sync:,.0f} | {ours:,.0f} | {ours / sync:.1f}x |", flush=True)


if __name__ == "__main__":
    main()
