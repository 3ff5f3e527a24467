"""Does SB3 train faster on the batched vector env? PPO and DQN, same hyperparameters,
``make_vec_env`` (DummyVecEnv of Monitor-wrapped copies) vs ``baselines.vec``.

    python benchmarks/bench_sb3_vec.py [--steps 30000]

Both runs use the shipped rl-zoo3 entry of GridWorld, one torch thread, and the same seed;
their trajectories are identical (``tests/test_vector.py``), so only the wall time differs.
"""

from __future__ import annotations

import argparse
import time

import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import Logger

from baselines.sb3 import SB3_ALGOS, algo_kwargs, load_hyperparams
from baselines.vec import make_sb3_vec_env

ENV_ID = "RLBasics/GridWorld-v0"


def train_seconds(algo: str, steps: int, batched: bool) -> float:
    entry = load_hyperparams(algo, ENV_ID)
    n = int(entry.get("n_envs", 1))
    make = make_sb3_vec_env if batched else make_vec_env
    venv = make(ENV_ID, n_envs=n, seed=0)
    agent = SB3_ALGOS[algo](
        entry.get("policy", "MlpPolicy"), venv, seed=0, device="cpu", **algo_kwargs(entry)
    )
    agent.set_logger(Logger(folder=None, output_formats=[]))
    start = time.perf_counter()
    agent.learn(total_timesteps=steps)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"{ENV_ID}, {args.steps} steps, shipped hyperparameters\n")
    print("| algo | n_envs | DummyVecEnv s | batched s | speed-up |")
    print("|---|---|---|---|---|")
    for algo in ("ppo", "dqn"):
        n = int(load_hyperparams(algo, ENV_ID).get("n_envs", 1))
        dummy = train_seconds(algo, args.steps, batched=False)
        ours = train_seconds(algo, args.steps, batched=True)
        print(f"| {algo} | {n} | {dummy:.2f} | {ours:.2f} | {dummy / ours:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
