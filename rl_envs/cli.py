"""The ``rlbasics`` command line.

This module, part of the truth layer, holds ``rlbasics envs`` (the registered envs) and
``rlbasics solve`` (an env's exact solution). It imports nothing of the learners. Their
commands (``compare``, ``bandit``, ``figure``, ``lq``, ``sweep``, ``report``) come from
``baselines.cli``. That module is found through the ``rlbasics.commands`` entry-point
group that pyproject.toml declares (:data:`COMMANDS_GROUP`). An entry point names a
function ``register(subparsers)``, which adds its commands to ``rlbasics``'s subparsers.
They may use the argument types and the error line here (:func:`error_line`,
:func:`number_type`, :func:`count_type`, :data:`seed_type`, :data:`gamma_type`,
:func:`parse_kwarg`), so that every command refuses bad input in the same words.

If an entry point cannot be loaded (a broken install), ``envs`` and ``solve`` still work.
The failure is printed, on one line, only when a command it would have added is asked for.
"""

from __future__ import annotations

import argparse
import ast
import inspect
import json
import sys
import textwrap
import time
from collections.abc import Callable, Sequence
from importlib.metadata import PackageNotFoundError, distribution, entry_points
from typing import Any

import gymnasium as gym
import numpy as np

import rl_envs
from rl_envs.checks import check_gamma, check_int, check_seed
from rl_envs.envs.base import TabularEnv
from rl_envs.model import TabularModel
from rl_envs.solvers import policy_iteration, value_iteration
from rl_envs.text import format_grid, policy_symbols, symbol_grid

__all__ = [
    "COMMANDS_GROUP",
    "build_parser",
    "count_type",
    "error_line",
    "gamma_type",
    "main",
    "number_type",
    "parse_kwarg",
    "seed_type",
    "shadowed_hint",
]

#: The entry-point group whose functions ``register(subparsers)`` add commands to
#: ``rlbasics`` (pyproject.toml: ``learners = "baselines.cli:register"``).
COMMANDS_GROUP = "rlbasics.commands"


def error_line(exc: BaseException) -> str:
    """An error as the one line the CLI prints: its first line (torch, for one, puts a
    tensor of a thousand lines in its messages), saying how many were left out."""
    lines = str(exc).strip().splitlines() or [type(exc).__name__]
    more = len(lines) - 1
    return lines[0] + (
        f" [{more} more line{'s' * (more > 1)} of {type(exc).__name__}]" if more else ""
    )


def number_type(
    check: Callable[..., Any], name: str, parse: type = int, **bounds: Any
) -> Callable[[str], Any]:
    """An argparse ``type`` that reads the text as ``parse`` (int or float) and hands it to
    ``check`` (one of :mod:`rl_envs.checks`): the CLI refuses exactly what a sweep file or
    the Python API refuses, with the same message. Text that does not parse goes to the
    check as it is, so that the message says what was expected (``--seed x``: "seed must be
    an integer in 0..4294967295, got 'x'")."""

    def convert(text: str) -> Any:
        try:
            value: Any = parse(text)
        except ValueError:
            value = text
        try:
            return check(name, value, **bounds)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    convert.__name__ = name  # argparse names the type in some messages
    return convert


def count_type(name: str, low: int = 1) -> Callable[[str], int]:
    """An argparse ``type``: an integer ``>= low`` (``check_int``), e.g. ``--timesteps``."""
    return number_type(check_int, name, low=low)


#: ``--seed``: an integer in 0..2**32 - 1 (``check_seed``).
seed_type = number_type(check_seed, "seed")
#: ``--gamma``: a finite discount in [0, 1] (``check_gamma``).
gamma_type = number_type(lambda name, value: check_gamma(value, name), "gamma", float)


def parse_kwarg(text: str) -> tuple[str, Any]:
    """An argparse ``type`` for ``-k KEY=VALUE`` (an env keyword argument): VALUE read as
    a Python literal (``-k step_reward=-2``, ``-k 'desc=["S..+", "...-"]'``), a bare word
    kept as a string (``-k opponent=random``)."""
    key, sep, value = text.partition("=")
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, ast.literal_eval(value)
    except (ValueError, SyntaxError):
        return key, value  # a bare word stays a string
    except (MemoryError, RecursionError):  # e.g. 100,000 nested unary minus signs
        raise argparse.ArgumentTypeError(
            f"cannot read the value of {key} ({len(value):,} characters): nested too deeply"
        ) from None


def _make(env_id: str, kwargs: dict[str, Any], gamma: float | None = None) -> TabularEnv:
    """The env to solve: an RLBasics tabular env, or a gymnasium toy_text env (FrozenLake,
    CliffWalking, Taxi) as the exact model of its ``P`` table under ``gamma`` (required:
    it has no textbook discount)."""
    mode = kwargs.get("render_mode")
    if mode is not None and not isinstance(mode, str):  # gymnasium's make calls .endswith
        raise SystemExit(f"rlbasics: {env_id}: render_mode must be a string or None, got {mode!r}")
    try:
        env = gym.make(env_id, **kwargs).unwrapped
    except gym.error.Error as exc:  # unknown id or version
        raise SystemExit(
            f"rlbasics: unknown env id {env_id!r} ({exc}); known: {', '.join(rl_envs.ENV_IDS)}"
        ) from None
    except ImportError as exc:  # "module:Id": the module is not there
        raise SystemExit(f"rlbasics: {env_id}: {error_line(exc)}") from None
    except (TypeError, ValueError) as exc:  # an unknown or bad keyword argument
        raise SystemExit(f"rlbasics: {env_id}: {error_line(exc)}") from None
    except LookupError as exc:  # gymnasium's FrozenLake: map_name='9x9' is a KeyError
        raise SystemExit(
            f"rlbasics: {env_id}: a keyword argument's value is not one it knows: {exc}"
        ) from None
    if not isinstance(env, TabularEnv) and isinstance(getattr(env, "P", None), dict):
        if gamma is None:
            raise SystemExit(
                f"rlbasics: {env_id} has no textbook gamma: give the discount with --gamma G"
            )
        try:
            return TabularEnv(TabularModel.from_toy_text(env), None, gamma=gamma)
        except (TypeError, ValueError) as exc:
            raise SystemExit(f"rlbasics: {env_id}: {error_line(exc)}") from None
    if not isinstance(env, TabularEnv):
        raise SystemExit(f"rlbasics: {env_id} has no tabular model to solve")
    return env


def _plain(value: Any) -> Any:
    """A keyword argument's default as ``-k`` and JSON write it: a tuple (a ``desc``) as a
    list."""
    return [_plain(v) for v in value] if isinstance(value, list | tuple) else value


def _env_row(env_id: str) -> dict[str, Any]:
    """What ``rlbasics envs`` says of ``env_id``: its source, γ, its size (tabular: states
    and actions; a bandit: arms; else ``continuous``) and its keyword arguments with their
    defaults (its class's ``__init__``)."""
    cls = gym.envs.registration.load_env_creator(gym.spec(env_id).entry_point)
    params = inspect.signature(cls).parameters.values()
    kwargs = {
        p.name: _plain(p.default)
        for p in params
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.default is not p.empty
    }
    env = gym.make(env_id).unwrapped
    try:
        model = getattr(env, "model", None)
        row: dict[str, Any] = {"id": env_id, "source": getattr(cls, "source", "")}
        row["gamma"] = getattr(env, "gamma", None)
        if isinstance(model, TabularModel):
            row.update(states=model.n_states, actions=model.n_actions)
        elif isinstance(env.action_space, gym.spaces.Discrete):  # the bandit: one state
            row.update(arms=int(env.action_space.n))
        else:
            row.update(continuous=True)
        row["kwargs"] = kwargs
    finally:
        env.close()
    return row


def _size(row: dict[str, Any]) -> str:
    if "states" in row:
        return f"{row['states']} states × {row['actions']} actions"
    return f"{row['arms']} arms" if "arms" in row else "continuous states and actions"


def cmd_envs(args: argparse.Namespace) -> int:
    rows = [_env_row(env_id) for env_id in rl_envs.ENV_IDS]
    if args.json:
        print(json.dumps(rows, indent=2, default=repr))  # a default JSON cannot hold: its repr
        return 0
    width = max(len(r["id"]) for r in rows)
    for row in rows:
        print(f"{row['id']:<{width}}  {row['source']}")
        print(f"    γ = {row['gamma']}, {_size(row)}")
        kwargs = ", ".join(f"{k}={v!r}" for k, v in row["kwargs"].items())
        print(textwrap.fill(f"kwargs: {kwargs}", width=100, initial_indent="    ",
                            subsequent_indent="            "))  # fmt: skip
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    made = dict(args.kwarg).get("gamma")
    if args.gamma is not None and made is not None and made != args.gamma:
        raise SystemExit(
            f"rlbasics: --gamma {args.gamma} and -k gamma={made} disagree: give the discount "
            "once (-k gamma makes the env's own; --gamma solves a shipped env under another)"
        )
    env = _make(args.env_id, dict(args.kwarg), args.gamma)
    gamma = env.gamma if args.gamma is None else args.gamma
    solver = value_iteration if args.method == "vi" else policy_iteration
    start = time.perf_counter()
    try:
        sol = solver(env.model, gamma=gamma)
    except (ValueError, RuntimeError) as exc:
        raise SystemExit(f"rlbasics: {args.env_id}: {error_line(exc)}") from None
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
            "V_grid": None
            if env.layout is None
            else [[None if np.isnan(v) else v for v in row] for row in env.to_grid(sol.V).tolist()],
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
    if env.layout is None:  # states are not cells of a grid: the start state's actions
        start = int(np.argmax(env.model.initial))
        print(f"\nstart state {start} ({env.model.n_states} states), q* of its actions:")
        for a in np.flatnonzero(env.model.action_mask[start]):
            star = "  optimal" if optimal[start, a] else ""
            print(f"  {names[a]:<10} {sol.Q[start, a]:.6g}{star}")
        print(f"expected return from the start distribution: {env.model.initial @ sol.V:.6g}")
        return 0
    print("\nV* (row 0 on top, # = wall)")
    print(format_grid(env.to_grid(sol.V)))
    print("\noptimal actions (all that tie; · = terminal)")
    print(symbol_grid(policy_symbols(env, optimal)))
    legend = ", ".join(f"{s} {n}" for s, n in zip(env.action_symbols, names, strict=True))
    print(f"\n{legend}")
    print(f"expected return from the start distribution: {env.model.initial @ sol.V:.6g}")
    return 0


def _add_envs(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "envs",
        help="list every registered RLBasics env: its source, γ, size and keyword arguments",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_envs)


def _add_solve(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("solve", help="print V* and the optimal policy of an env")
    p.add_argument("env_id", help="e.g. RLBasics/GridWorld-v0")
    p.add_argument(
        "--gamma",
        type=gamma_type,
        default=None,
        help="discount (default: the env's textbook gamma; needed for gymnasium's toy_text "
        "envs, e.g. FrozenLake-v1)",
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
        type=parse_kwarg,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="env keyword argument, e.g. step_reward=-2",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_solve)


def _add_entry_point_commands(sub: argparse._SubParsersAction) -> list[str]:
    """Call each :data:`COMMANDS_GROUP` entry point's ``register(sub)``, in the order of
    their names; return what failed, one line each (an entry point that does not import,
    a ``register`` that raises, a command name already taken: argparse refuses it from
    Python 3.11), and never raise: ``envs`` and ``solve`` must work whatever another
    package installed. A ``register`` that fails half way leaves the commands it added
    before the failure."""
    try:
        found = sorted(entry_points(group=COMMANDS_GROUP), key=lambda ep: ep.name)
    except Exception as exc:  # unreadable package metadata
        return [f"the {COMMANDS_GROUP} entry points cannot be read: {error_line(exc)}"]
    if not found:
        return [
            f"no {COMMANDS_GROUP} entry point is installed (the learners' commands are "
            "registered by installing rlbasics: pip install -e .)"
        ]
    failures = []
    for ep in found:
        try:
            ep.load()(sub)
        except Exception as exc:  # another package's code: name it, do not crash
            failures.append(
                f"the {COMMANDS_GROUP} entry point {ep.name} = {ep.value} failed: "
                f"{type(exc).__name__}: {error_line(exc)}{shadowed_hint(ep.value)}"
            )
    return failures


def shadowed_hint(module: str) -> str:
    """Why ``module``, part of RLBasics' ``baselines`` package, may not import: another
    installed distribution of that name (OpenAI's ``baselines``) comes first on sys.path.
    The hint (starting with a space) or ""."""
    if module.partition(".")[0].partition(":")[0] != "baselines":
        return ""
    try:
        other = distribution("baselines")
    except PackageNotFoundError:
        return ""
    return (
        f" (another package named 'baselines' is installed: baselines {other.version} at "
        f"{other.locate_file('')}, and hides RLBasics' learners; use a separate virtualenv, "
        "or `pip uninstall baselines`)"
    )


def _build() -> tuple[argparse.ArgumentParser, argparse._SubParsersAction, list[str]]:
    parser = argparse.ArgumentParser(
        prog="rlbasics", description="Textbook RL environments and their exact solutions."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    _add_envs(sub)
    _add_solve(sub)
    failures = _add_entry_point_commands(sub)
    return parser, sub, failures


def build_parser() -> argparse.ArgumentParser:
    """``rlbasics``'s parser: ``envs``, ``solve`` and the commands of every
    :data:`COMMANDS_GROUP` entry point that loads."""
    return _build()[0]


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``rlbasics`` with ``argv`` (default: ``sys.argv[1:]``); return its exit code.

    A command that is not there because an entry point failed to load is refused on one
    line naming that failure (argparse's exit code 2), not with argparse's bare "invalid
    choice"."""
    parser, sub, failures = _build()
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    if failures and command is not None and command not in sub.choices:
        parser.error(
            f"argument command: invalid choice: {command!r} (choose from "
            f"{', '.join(map(repr, sub.choices))}); {'; '.join(failures)}"
        )
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
