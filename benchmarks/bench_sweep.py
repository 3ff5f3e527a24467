"""The sweep runner's overhead and parallel speed-up, against running the same runs one
after another in this process (``run_one`` in a loop: no processes, no store).

    python benchmarks/bench_sweep.py [--runs 16] [--steps 100000] [--workers 2] [--ray]

Each run is ``compare`` of Q-learning on GridWorld for ``--steps`` steps (a different seed
each). The local backend pays for spawning workers (each imports numpy, gymnasium and the
learners) and for a durable write per row; ``--ray`` adds Ray tasks on a Ray instance this
benchmark starts (its start-up time is counted apart). With W workers on W free cores, the
ideal ratio is W.
"""

from __future__ import annotations

import argparse
import os
import secrets
import tempfile
import time

from baselines.sweep import RunConfig, Sweep, run_one, run_sweep


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=16)
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--ray", action="store_true", help="also the ray backend (local)")
    args = parser.parse_args()

    runs = tuple(
        RunConfig("RLBasics/GridWorld-v0", "q-learning", seed, args.steps)
        for seed in range(args.runs)
    )
    sweep = Sweep(name="bench", text="", runs=runs)
    run_one(runs[0].to_dict())  # warm: imports and the env's model, as a worker's first run

    start = time.perf_counter()
    for run in runs:
        assert run_one(run.to_dict())["status"] == "ok"
    serial = time.perf_counter() - start
    print(f"{args.runs} runs of q-learning on GridWorld, {args.steps} steps each")
    print(f"  serial loop in this process     {serial:7.2f} s   (baseline)")

    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as store:
        start = time.perf_counter()
        outcome = run_sweep(sweep, store, workers=args.workers, progress=False)
        local = time.perf_counter() - start
        assert len(outcome.ok) == args.runs, outcome.failed
    print(
        f"  local backend, {args.workers} workers       {local:7.2f} s   "
        f"{serial / local:.2f}x the serial loop (ideal {args.workers}x)"
    )
    if args.ray:
        import ray

        # Ray's session files go to a folder of this benchmark's, not /tmp/ray
        ray_tmp = tempfile.TemporaryDirectory(prefix="bench-ray-")
        os.environ["RAY_TMPDIR"] = ray_tmp.name
        # a token of its own: else Ray writes a new one to ~/.ray/auth_token
        os.environ.setdefault("RAY_AUTH_TOKEN", secrets.token_hex(32))

        start = time.perf_counter()
        ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
        boot = time.perf_counter() - start
        ray.shutdown()
        with tempfile.TemporaryDirectory(prefix="bench-sweep-") as store:
            start = time.perf_counter()
            outcome = run_sweep(sweep, store, backend="ray", progress=False)
            elapsed = time.perf_counter() - start
            assert len(outcome.ok) == args.runs, outcome.failed
        print(
            f"  ray backend (a local instance)  {elapsed:7.2f} s   "
            f"{serial / elapsed:.2f}x the serial loop; {serial / (elapsed - boot):.2f}x without "
            f"Ray's start-up ({boot:.1f} s)"
        )
        ray_tmp.cleanup()


if __name__ == "__main__":
    main()
