"""The ``rlbasics`` command line: list the environments, print their exact solutions."""

from __future__ import annotations

import argparse
import ast
import json
import sys
import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

import rl_envs
from rl_envs.envs.base import TabularEnv
from rl_envs.solvers import policy_iteration, value_iteration


def _parse_kwarg(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, ast.literal_eval(value)
    except (ValueError, SyntaxError):
        return key, value  # a bare word stays a string


def _make(env_id: str, kwargs: dict[str, Any]) -> TabularEnv:
    try:
        env = gym.make(env_id, **kwargs).unwrapped
    except gym.error.Error as exc:  # unknown id or version
        raise SystemExit(
            f"rlbasics: unknown env id {env_id!r} ({exc}); known: {', '.join(rl_envs.ENV_IDS)}"
        ) from None
    except (TypeError, ValueError) as exc:  # an unknown or bad keyword argument
        raise SystemExit(f"rlbasics: {env_id}: {exc}") from None
    if not isinstance(env, TabularEnv):
        raise SystemExit(f"rlbasics: {env_id} has no tabular model to solve")
    return env


def format_grid(grid: np.ndarray, fmt: str = "{:8.3f}", blank: str = "#") -> str:
    """A 2-D array as aligned text; NaN cells (walls) print as ``blank``."""
    width = len(fmt.format(0.0))
    lines = []
    for row in grid:
        cells = [
            blank.rjust(width) if isinstance(v, float) and np.isnan(v) else fmt.format(v)
            for v in row
        ]
        lines.append(" ".join(cells))
    return "\n".join(lines)


def policy_symbols(env: TabularEnv, optimal: np.ndarray) -> np.ndarray:
    """One string per cell: the symbols of every optimal action ('·' for terminal states)."""
    symbols = np.array(list(env.action_symbols))
    labels = ["".join(symbols[row]) for row in optimal]
    labels = ["·" if term else lab for lab, term in zip(labels, env.model.terminal, strict=True)]
    grid = np.full(env.layout.shape, "#", dtype=object)
    cells = env.layout.cells
    grid[cells[:, 0], cells[:, 1]] = labels
    return grid


def cmd_envs(args: argparse.Namespace) -> int:
    rows = []
    for env_id in rl_envs.ENV_IDS:
        spec = gym.spec(env_id)
        cls = gym.envs.registration.load_env_creator(spec.entry_point)
        rows.append((env_id, getattr(cls, "source", "")))
    if args.json:
        print(json.dumps([{"id": i, "source": s} for i, s in rows], indent=2))
    else:
        width = max(len(i) for i, _ in rows)
        for env_id, source in rows:
            print(f"{env_id:<{width}}  {source}")
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    env = _make(args.env_id, dict(args.kwarg))
    gamma = env.gamma if args.gamma is None else args.gamma
    solver = value_iteration if args.method == "vi" else policy_iteration
    start = time.perf_counter()
    try:
        sol = solver(env.model, gamma=gamma)
    except (ValueError, RuntimeError) as exc:
        raise SystemExit(f"rlbasics: {args.env_id}: {exc}") from None
    seconds = time.perf_counter() - start
    optimal = sol.optimal_actions
    names = env.model.action_names or tuple(str(a) for a in range(env.model.n_actions))
    if args.json:
        out = {
            "env_id": args.env_id,
            "gamma": gamma,
            "method": args.method,
            "iterations": sol.iterations,
            "seconds": seconds,
            "V": sol.V.tolist(),
            "V_grid": [
                [None if np.isnan(v) else v for v in row] for row in env.to_grid(sol.V).tolist()
            ],
            "Q": [[None if not np.isfinite(q) else q for q in row] for row in sol.Q.tolist()],
            "policy": sol.policy.tolist(),
            "optimal_actions": [[names[a] for a in np.flatnonzero(row)] for row in optimal],
            "terminal": env.model.terminal.tolist(),
            "return": float(env.model.initial @ sol.V),
        }
        print(json.dumps(out, indent=2))
        return 0
    method = "value iteration" if args.method == "vi" else "policy iteration"
    print(
        f"{args.env_id}  gamma={gamma}  {method}: {sol.iterations} iterations, "
        f"{seconds * 1e3:.2f} ms"
    )
    print("\nV* (row 0 on top, # = wall)")
    print(format_grid(env.to_grid(sol.V)))
    print("\noptimal actions (all that tie; · = terminal)")
    symbols = policy_symbols(env, optimal)
    width = max(len(s) for s in symbols.ravel())
    print("\n".join(" ".join(s.rjust(max(width, 2)) for s in row) for row in symbols))
    legend = ", ".join(f"{s} {n}" for s, n in zip(env.action_symbols, names, strict=True))
    print(f"\n{legend}")
    print(f"expected return from the start distribution: {env.model.initial @ sol.V:.6g}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rlbasics", description="Textbook RL environments and their exact solutions."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("envs", help="list every registered RLBasics env with its source")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_envs)
    p = sub.add_parser("solve", help="print V* and the optimal policy of an env")
    p.add_argument("env_id", help="e.g. RLBasics/GridWorld-v0")
    p.add_argument(
        "--gamma", type=float, default=None, help="discount (default: the env's textbook gamma)"
    )
    p.add_argument(
        "--method",
        choices=("vi", "pi"),
        default="vi",
        help="value iteration (default) or policy iteration",
    )
    p.add_argument(
        "-k",
        "--kwarg",
        type=_parse_kwarg,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="env keyword argument, e.g. step_reward=-2",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_solve)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
