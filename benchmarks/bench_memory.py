"""Peak memory and time of building a large room's exact model, against the model's own size.

    python benchmarks/bench_memory.py                  # 10^6 and 9·10^6 cells (about 2 minutes)
    python benchmarks/bench_memory.py --sides 316 1000 # other rooms

Each build runs in a fresh interpreter, so that one build's freed memory cannot hide the
next one's peak. The child imports everything, makes the ``desc`` strings (CliffRoom: 10% red
cells at random, as in ``bench_scale.py``; RobotRoom: an open room, 3 outcomes per action),
then reads its resident set (the baseline; on macOS, without ``/proc``, its peak so far),
builds the model with the env's ``*_model`` function (``max_bytes=None``: rooms above the
default bound are built too) and reads its peak resident set (``ru_maxrss``). "build peak"
is peak minus baseline: the most memory the build held at once. "model" counts every
distinct buffer the finished model keeps (``P``, ``R``, the CSR transitions, the expected
rewards and the per-state arrays), each shared buffer once. "estimate" is what the builders'
size check predicts before allocating (``BUILD_PEAK_FACTOR`` x ``model_bytes``), and
whether the default ``max_bytes`` (``MAX_BUILD_BYTES``) lets the room through.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import gc, json, resource, sys, time
import numpy as np
from rl_envs.envs.cliff_room import cliff_room_model
from rl_envs.envs.robot_room import robot_room_model
from rl_envs.envs import grid as layout

def rss():
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:  # macOS: no /proc; the peak so far is the baseline
        pass
    return peak()

def peak():
    kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb if sys.platform == "darwin" else kb * 1024

def model_bytes(m):
    arrays = [m.terminal, m.initial, m.action_mask, m.reward, *m.transitions()]
    for M in (m.P, m.R):
        arrays += [M.data, M.indices, M.indptr] if m.is_sparse else [M]
    seen, total = set(), 0
    for a in arrays:
        while a.base is not None and isinstance(a.base, np.ndarray):
            a = a.base
        key = a.__array_interface__["data"][0] if a.base is None else id(a.base)
        if key not in seen:
            seen.add(key)
            total += a.nbytes
    return total

env, side = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(0)
if env == "cliff_room":
    grid = np.where(rng.random((side, side)) < 0.1, "R", ".")
    grid[0, 0], grid[-1, -1] = "S", "G"
    build = cliff_room_model
else:
    grid = np.full((side, side), ".")
    grid[0, -1], grid[1, -1], grid[-1, 0] = "+", "-", "S"
    build = robot_room_model
desc = ["".join(r) for r in grid]
del grid
gc.collect()
base = rss()
start = time.perf_counter()
m = build(desc, max_bytes=None)
seconds = time.perf_counter() - start
K = 1 if env == "cliff_room" else 3
estimate = layout.BUILD_PEAK_FACTOR * layout.model_bytes(m.n_states, 4, K)
print(json.dumps({"S": m.n_states, "nnz": m.nnz, "seconds": seconds,
                  "peak": peak() - base, "model": model_bytes(m), "estimate": estimate,
                  "allowed": estimate <= layout.MAX_BUILD_BYTES}))
"""


def measure(env: str, side: int) -> dict:
    args = [sys.executable, "-c", CHILD, env, str(side)]
    out = subprocess.run(args, capture_output=True, text=True)
    if out.returncode:
        return {"error": out.stderr.strip().splitlines()[-1]}
    return json.loads(out.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, nargs="+", default=[1000, 3000])
    parser.add_argument("--envs", nargs="+", default=["cliff_room", "robot_room"])
    args = parser.parse_args()
    print(
        "| env | cells | transitions | build | build peak | model | peak / model "
        "| estimate (default bound) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for env in args.envs:
        for side in args.sides:
            r = measure(env, side)
            if "error" in r:
                print(f"| {env} | {side * side:,} | — | {r['error']} | | | | |", flush=True)
                continue
            verdict = "built" if r["allowed"] else "refused"
            print(
                f"| {env} | {r['S']:,} | {r['nnz']:,} | {r['seconds']:.2f} s "
                f"| {r['peak'] / 2**20:,.0f} MB | {r['model'] / 2**20:,.0f} MB "
                f"| {r['peak'] / r['model']:.2f} "
                f"| {r['estimate'] / 2**20:,.0f} MB ({verdict}) |",
                flush=True,
            )


if __name__ == "__main__":
    main()
