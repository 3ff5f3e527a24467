"""The ``rlbasics`` command line: list the environments, print their exact solutions, train
and judge learners, draw the bandit figures."""

from __future__ import annotations

import argparse
import ast
import contextlib
import json
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import rl_envs
from rl_envs.checks import check_gamma, check_int, check_seed
from rl_envs.envs.base import TabularEnv
from rl_envs.model import TabularModel
from rl_envs.solvers import policy_iteration, value_iteration
from rl_envs.text import format_grid, policy_symbols, symbol_grid


def _line(exc: BaseException) -> str:
    """An error as the one line the CLI prints: its first line (torch, for one, puts a
    tensor of a thousand lines in its messages), saying how many were left out."""
    lines = str(exc).strip().splitlines() or [type(exc).__name__]
    more = len(lines) - 1
    return lines[0] + (
        f" [{more} more line{'s' * (more > 1)} of {type(exc).__name__}]" if more else ""
    )


def _write(atomic_write: Callable[..., None], path: Path, write: Callable[[Path], None]) -> None:
    """``atomic_write(path, write)``, a failure (a full disk, a folder gone) as one line."""
    try:
        atomic_write(path, write)
    except OSError as exc:
        raise SystemExit(f"rlbasics: cannot write {path}: {_line(exc)}") from None


def _arg(check: Callable[..., Any], name: str, parse: type = int, **bounds: Any) -> Callable:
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


_SEED = _arg(check_seed, "seed")
_GAMMA = _arg(lambda name, value: check_gamma(value, name), "gamma", float)


def _count(name: str, low: int = 1) -> Callable:
    return _arg(check_int, name, low=low)


def _parse_kwarg(text: str) -> tuple[str, Any]:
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
        raise SystemExit(f"rlbasics: {env_id}: {_line(exc)}") from None
    except (TypeError, ValueError) as exc:  # an unknown or bad keyword argument
        raise SystemExit(f"rlbasics: {env_id}: {_line(exc)}") from None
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
            raise SystemExit(f"rlbasics: {env_id}: {_line(exc)}") from None
    if not isinstance(env, TabularEnv):
        raise SystemExit(f"rlbasics: {env_id} has no tabular model to solve")
    return env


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
    env = _make(args.env_id, dict(args.kwarg), args.gamma)
    gamma = env.gamma if args.gamma is None else args.gamma
    solver = value_iteration if args.method == "vi" else policy_iteration
    start = time.perf_counter()
    try:
        sol = solver(env.model, gamma=gamma)
    except (ValueError, RuntimeError) as exc:
        raise SystemExit(f"rlbasics: {args.env_id}: {_line(exc)}") from None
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


@contextlib.contextmanager
def _needs_baselines(command: str, extra: str = "baselines") -> Iterator[None]:
    """Imports inside the block come from an extra (``baselines``, ``sweep``): say how to
    get it."""
    try:
        yield
    except ImportError as exc:
        raise SystemExit(
            f"rlbasics {command} needs the {extra} extra ({exc.name} is missing): "
            f"pip install -c constraints.txt -e '.[{extra}]'"
        ) from None


def cmd_compare(args: argparse.Namespace) -> int:
    with _needs_baselines("compare"):
        from baselines import ALGOS, compare
    if args.algo not in ALGOS:
        raise SystemExit(f"rlbasics: unknown algo {args.algo!r}; known: {', '.join(ALGOS)}")
    try:
        result = compare(
            args.env_id,
            algo=args.algo,
            timesteps=args.timesteps,
            seed=args.seed,
            out=args.out,
            hyperparams=args.hyperparams,
            eval_freq=args.eval_freq,
            progress_bar=not args.no_progress,
            tasks=args.tasks,
            gamma=args.gamma,
        )
    except (ValueError, TypeError, OSError, ImportError, RuntimeError) as exc:
        raise SystemExit(f"rlbasics: {_line(exc)}") from None
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
        return 0
    print(result.report)
    print()
    print(result.summary())
    if args.out:
        names = sorted(p.name for p in Path(args.out).iterdir() if not p.name.startswith("."))
        files = [n for n in names if not n.startswith("task-")]
        if len(files) < len(names):
            files.append(f"task-<i>/ for {len(names) - len(files)} tasks")
        print(f"\nwrote {args.out}/: {', '.join(files)}")
    return 0


def cmd_bandit(args: argparse.Namespace) -> int:
    with _needs_baselines("bandit"):
        from tqdm import tqdm

        from baselines import plots
        from baselines.bandits import figure_table, reproduce_figure
        from baselines.files import atomic_write, check_writable

    try:
        out = check_writable(Path(args.out))
    except OSError as exc:
        raise SystemExit(f"rlbasics: {_line(exc)}") from None
    bar = None

    def progress(total: int):
        nonlocal bar
        bar = tqdm(
            total=total,
            desc=f"Figure {args.figure}",
            unit="testbed",
            file=sys.stderr,
            disable=True if args.no_progress else None,
        )
        return bar.update

    try:
        data = reproduce_figure(
            args.figure, runs=args.runs, steps=args.steps, seed=args.seed, progress=progress
        )
    except ValueError as exc:
        raise SystemExit(f"rlbasics: {_line(exc)}") from None
    if bar is not None:
        bar.close()
    png, js = out / f"figure-{args.figure}.png", out / f"figure-{args.figure}.json"
    _write(atomic_write, png, lambda p: plots.bandit_figure(data, p))
    curves = {
        label: {
            "method": r.method,
            "params": r.params,
            "average_reward": r.average_reward.tolist(),
            "optimal_action": r.optimal_action.tolist(),
        }
        for label, r in data.results.items()
    }
    sweeps = {
        family: [
            {
                "value": v,
                "method": r.method,
                "average_reward": r.overall_average_reward[0],
                "se": r.overall_average_reward[1],
            }
            for v, r in points
        ]
        for family, points in data.sweeps.items()
    }
    record = {
        "figure": args.figure,
        "runs": args.runs,
        "steps": args.steps,
        "seed": args.seed,
        "best_average_reward": data.best_average_reward,
        "curves": curves,
        "sweeps": sweeps,
    }
    text = json.dumps(record, indent=1)
    _write(atomic_write, js, lambda p: p.write_text(text + "\n"))
    print(figure_table(data))
    print(f"\nwrote {png} and {js} ({args.runs} runs x {args.steps} steps)")
    return 0


def cmd_figure(args: argparse.Namespace) -> int:
    with _needs_baselines("figure"):
        from baselines import plots
        from baselines.compare import _jsonable
        from baselines.files import atomic_write, check_writable
        from baselines.geron import error_curves
    try:
        out = check_writable(Path(args.out))
        data = error_curves(
            args.env,
            sweeps=args.sweeps,
            steps=args.steps,
            seed=args.seed,
            dqn=not args.no_dqn,
            dqn_steps=args.dqn_steps,
            gamma=args.gamma,
        )
    except (ValueError, TypeError, OSError, RuntimeError) as exc:
        raise SystemExit(f"rlbasics: {_line(exc)}") from None
    except ImportError as exc:  # DQN's curve needs SB3
        raise SystemExit(
            f"rlbasics figure: the DQN curve needs the baselines extra ({exc.name} is "
            "missing): pip install -c constraints.txt -e '.[baselines]', or --no-dqn"
        ) from None
    stem = f"figure-{args.figure}"
    _write(atomic_write, out / f"{stem}.png", lambda p: plots.error_curves_figure(data, p))
    curves = [data.sweeps, *data.learners]
    table = {
        "env_id": data.env_id,
        "gamma": data.gamma,
        "Q_star": [[None if not np.isfinite(q) else q for q in row] for row in data.Q_star],
        "curves": [
            {
                "label": c.label,
                "x": c.x,
                "error": c.error,
                "params": {k: _jsonable(v) for k, v in c.params.items()},
            }
            for c in curves
        ],
    }
    text = json.dumps(table, indent=2)
    _write(atomic_write, out / f"{stem}.json", lambda p: p.write_text(text + "\n"))
    print(f"{data.env_id}  γ = {data.gamma}: max |Q̂ − q*| (exact q*)")
    for c in curves:
        unit = "sweeps" if c is data.sweeps else "steps"
        print(f"  {c.label:40s} {c.error[-1]:10.4g} after {c.x[-1]} {unit}")
    print(f"wrote {out}/: {stem}.png, {stem}.json")
    return 0


def cmd_lq(args: argparse.Namespace) -> int:
    with _needs_baselines("lq"):
        from baselines import plots
        from baselines.files import atomic_write, check_writable
        from baselines.lq import run_variants
    if args.method == "ppo":
        args.env_id, args.algo, args.hyperparams, args.eval_freq, args.tasks, args.gamma = (
            "RLBasics/LinearQuadratic-v0", "ppo", None, None, None, None
        )  # fmt: skip
        args.timesteps = args.iterations
        return cmd_compare(args)
    system = rl_envs.envs.LQSystem()
    try:
        runs = run_variants(args.method, iterations=args.iterations, seed=args.seed)
    except ValueError as exc:
        raise SystemExit(f"rlbasics: {_line(exc)}") from None
    summaries = {label: run.summary() for label, run in runs.items()}
    out = None
    if args.out:
        try:
            out = check_writable(Path(args.out))
        except OSError as exc:
            raise SystemExit(f"rlbasics: {_line(exc)}") from None
        png, js = out / f"lq-{args.method}.png", out / f"lq-{args.method}.json"
        _write(atomic_write, png, lambda p: plots.lq_figure(runs, system, 50, p))
        curves = {label: {**summaries[label], "J_curve": [None if not np.isfinite(j) else j
                  for j in run.J.tolist()], "thetas": run.thetas.tolist()}
                  for label, run in runs.items()}  # fmt: skip
        text = json.dumps(curves, indent=1)
        _write(atomic_write, js, lambda p: p.write_text(text + "\n"))
    if args.json:
        print(json.dumps(summaries, indent=2))
        return 0
    first = next(iter(summaries.values()))
    print(
        f"deck 001's LQ system, T = 50: J* = {first['J_star']:.4f} (Riccati, time-varying); "
        f"best stationary θ* = ({first['theta_star_stationary'][0]:.5f}, "
        f"{first['theta_star_stationary'][1]:.5f}), J = {first['J_star_stationary']:.4f}"
    )
    for label, m in summaries.items():
        if m["diverged_at"] is not None or not np.isfinite(m["J"]):
            at = m["diverged_at"] or m["iterations"]
            print(f"  {label:44s} diverged at update {at}")
            continue
        k = m["iterations_to_1pct"]
        print(
            f"  {label:44s} θ = ({m['theta'][0]:+.5f}, {m['theta'][1]:+.5f})  J = {m['J']:.4f}"
            f"  J*/J = {m['normalized_score']:.4f}  within 1% of J* at update "
            + ("never" if k is None else str(k))
        )
    if out is not None:
        print(f"\nwrote {out}/lq-{args.method}.png and lq-{args.method}.json")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    with _needs_baselines("sweep"):
        from baselines.sweep import DEFAULT_ROOT, SweepError, load_sweep, run_sweep
    try:
        sweep = load_sweep(args.file)
    except SweepError as exc:
        raise SystemExit(f"rlbasics: {_line(exc)}") from None
    store = Path(args.out) if args.out else DEFAULT_ROOT / sweep.name
    if args.dry_run:  # the sweep's own plan: what it would refuse, move, replace and run
        from baselines.sweep import plan_sweep

        try:
            plan = plan_sweep(sweep, store)
        except (OSError, RuntimeError) as exc:
            raise SystemExit(f"rlbasics: the sweep would refuse: {_line(exc)}") from None
        todo = {run.run_id for run in plan.todo}
        for run in sweep.runs:
            print(f"{'todo' if run.run_id in todo else 'done'}  {run.run_id}  {run.variant}")
        if plan.move:
            print(
                f"would move {len(plan.move)} files to {store / 'quarantine'}/ (not valid rows; "
                "their runs are redone):"
            )
            for name, why in plan.move:
                print(f"  {name}: {why}")
        for name, why in plan.ignored:
            print(f"ignored in {store / 'results'}: {name}: {why}")
        if plan.history is not None:
            print(
                f"would replace {store / 'sweep.toml'} by {args.file} (it names every stored "
                f"run), the old one kept as {plan.history}"
            )
        print(f"{len(sweep.runs)} runs, {len(todo)} to do; store {store}")
        return 0
    start = time.perf_counter()

    def stop(signum: int, frame: Any) -> None:  # `kill`: stop as Ctrl-C does, store intact
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        outcome = run_sweep(
            sweep,
            store,
            backend=args.backend,
            workers=args.workers,
            address=args.address,
            progress=not args.no_progress,
        )
    except KeyboardInterrupt:
        print(f"\nrlbasics: interrupted; finished runs are stored in {store}/results; run "
              "the same command again to do the rest", file=sys.stderr)  # fmt: skip
        return 130
    except (ValueError, OSError, RuntimeError, ImportError) as exc:
        raise SystemExit(f"rlbasics: {_line(exc)}") from None
    finally:
        signal.signal(signal.SIGTERM, previous)
    ran = len(outcome.ok) + len(outcome.failed)
    print(
        f"{sweep.name}: {outcome.total} runs: {outcome.skipped} finished before, {ran} run now "
        f"({len(outcome.ok)} ok, {len(outcome.failed)} failed) in "
        f"{time.perf_counter() - start:.1f} s; store {outcome.store}"
    )
    if outcome.failed:
        print(
            f"{len(outcome.failed)} runs failed (their errors are in their rows); run the same "
            "command again to retry them",
            file=sys.stderr,
        )
        return 1
    print(f"next: rlbasics report {outcome.store}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    with _needs_baselines("report", extra="sweep"):
        import arch.bootstrap  # noqa: F401  (checked here, used by the report)
        import pandas  # noqa: F401

        from baselines.report import write_report
    try:
        report = write_report(
            args.store, out=args.out, reps=args.reps, seed=args.seed, plots=not args.no_plots
        )
    except (ValueError, OSError) as exc:
        raise SystemExit(f"rlbasics: {_line(exc)}") from None
    if args.json:
        print(report.summary.to_json(orient="records", indent=2))
        for name, why in report.skipped:  # never silent: stdout stays pure JSON
            print(f"rlbasics: skipped {name}: {why}", file=sys.stderr)
        return 0
    print(report.text)
    print(f"\nwrote {report.out}/: {', '.join(p.name for p in report.files)}")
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
        "--gamma",
        type=_GAMMA,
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
        type=_parse_kwarg,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="env keyword argument, e.g. step_reward=-2",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("compare", help="train a learner and judge it against the exact truth")
    p.add_argument("env_id", help="e.g. RLBasics/GridWorld-v0")
    p.add_argument(
        "--algo",
        default="dqn",
        help="dqn (default), ppo, a2c (Stable-Baselines3) or a tabular learner: mc, "
        "mc-every-visit, mc-es, mc-control, td0, n-step-td, sarsa, q-learning, q-learning-f, "
        "afterstate-td (tic-tac-toe)",
    )
    p.add_argument(
        "--timesteps",
        type=_count("timesteps"),
        default=None,
        help="training budget (default: the shipped hyperparameters' n_timesteps)",
    )
    p.add_argument("--seed", type=_SEED, default=0)
    p.add_argument(
        "--gamma",
        type=_GAMMA,
        default=None,
        help="discount the learner trains with and is judged under (default: the env's "
        "textbook gamma; needed for gymnasium's toy_text envs, e.g. FrozenLake-v1)",
    )
    p.add_argument(
        "--out", default=None, help="directory for the model, result.json, report and PNG figures"
    )
    p.add_argument(
        "--hyperparams",
        default=None,
        metavar="FILE",
        help="an rl-zoo3 YAML file (default: baselines/hyperparams/ALGO.yml)",
    )
    p.add_argument(
        "--eval-freq",
        type=_count("eval_freq"),
        default=None,
        help="steps between exact evaluations (default: budget / 50)",
    )
    p.add_argument(
        "--tasks",
        type=_count("tasks"),
        default=None,
        help="bandit envs: independent tasks, a fresh agent on each (default 20)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("bandit", help="draw Sutton & Barto's Figures 2.2-2.6 (10-armed testbed)")
    p.add_argument("--figure", required=True, choices=("2.2", "2.3", "2.4", "2.5", "2.6"))
    p.add_argument(
        "--runs", type=_count("runs"), default=2000, help="independent tasks (book: 2000)"
    )
    p.add_argument(
        "--steps", type=_count("steps"), default=1000, help="pulls per task (book: 1000)"
    )
    p.add_argument("--seed", type=_SEED, default=0)
    p.add_argument("--out", default=".", help="directory for figure-N.png and figure-N.json")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_bandit)

    p = sub.add_parser(
        "figure",
        help="Géron's Figure 18-9: exact error of Q-value iteration, Q-learning and DQN",
    )
    p.add_argument("figure", choices=("18-9",))
    p.add_argument("--env", default="RLBasics/ThreeStateMDP-v0", help="any tabular RLBasics env")
    p.add_argument(
        "--sweeps", type=_count("sweeps"), default=50, help="Q-value iteration sweeps (Géron: 50)"
    )
    p.add_argument(
        "--steps", type=_count("steps"), default=10_000, help="Q-learning steps (Géron: 10,000)"
    )
    p.add_argument(
        "--dqn-steps", type=_count("dqn_steps"), default=None, help="DQN budget (default: shipped)"
    )
    p.add_argument("--no-dqn", action="store_true", help="leave DQN out (no SB3 needed)")
    p.add_argument("--seed", type=_SEED, default=0)
    p.add_argument(
        "--gamma",
        type=_GAMMA,
        default=None,
        help="discount (default: the env's textbook gamma; needed for toy_text envs)",
    )
    p.add_argument("--out", default=".", help="directory for figure-18-9.png and .json")
    p.set_defaults(func=cmd_figure)

    p = sub.add_parser(
        "lq", help="deck 001's learners on the LQ system against the Riccati optimum"
    )
    p.add_argument("--method", required=True, choices=("reinforce", "es", "cma", "ppo"))
    p.add_argument(
        "--iterations",
        type=_count("iterations"),
        default=None,
        help="updates (ppo: environment steps); default: the method's own",
    )
    p.add_argument("--seed", type=_SEED, default=0)
    p.add_argument("--out", default=None, help="directory for the figure and the JSON curves")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (ppo)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_lq)

    p = sub.add_parser(
        "sweep", help="run envs x algos x seeds from a TOML file into a resumable store"
    )
    p.add_argument("file", help="the sweep file (see baselines/sweep.py or the README)")
    p.add_argument(
        "--backend", choices=("local", "ray"), default="local",
        help="local: a process per core (default); ray: Ray tasks",
    )  # fmt: skip
    p.add_argument(
        "--address",
        default=None,
        help="ray: ray://HOST:10001 (Ray Client), HOST:6379 (on a cluster node) or auto; "
        "default: a Ray instance on this machine",
    )
    p.add_argument(
        "--workers", type=_count("workers"), default=None, help="local processes (default: cores)"
    )
    p.add_argument("--out", default=None, help="the store (default: runs/<the file's name>)")
    p.add_argument("--dry-run", action="store_true", help="list the runs, run none")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("report", help="IQM, bootstrap CIs and plots of a sweep's store")
    p.add_argument("store", help="a sweep's store, e.g. runs/my-sweep")
    p.add_argument("--out", default=None, help="where to write (default: STORE/report)")
    p.add_argument(
        "--reps", type=_count("reps"), default=10_000, help="bootstrap resamples (default 10,000)"
    )
    p.add_argument("--seed", type=_SEED, default=0, help="seeds the bootstrap")
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.add_argument("--json", action="store_true", help="print the summary table as JSON")
    p.set_defaults(func=cmd_report)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
