"""The learners' commands of ``rlbasics``: compare, bandit, figure, lq, sweep, report and
hyperparams.

:func:`register` adds them to ``rlbasics``'s subcommands. ``rl_envs.cli`` finds it through
the ``rlbasics.commands`` entry point in pyproject.toml, so the truth layer never imports
the learners. At load this module imports only the standard library and :mod:`rl_envs`,
so registering never fails for want of an extra. Each command imports what it needs when
it runs. If an extra is missing, the command says which one to install
(``pip install -c constraints.txt -e '.[EXTRA]'``) instead of printing a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rl_envs.cli import count_type, error_line, gamma_type, parse_kwarg, seed_type, shadowed_hint
from rl_envs.lq_system import LQSystem

__all__ = ["EXTRA_MODULES", "register"]

#: The modules each extra of pyproject.toml installs, as imported. An ImportError naming
#: one of them says to install its extra. ``sweep`` and ``ray`` include ``baselines``: a
#: module is listed under the first extra that brings it.
EXTRA_MODULES: dict[str, tuple[str, ...]] = {
    "baselines": (
        "stable_baselines3",
        "torch",
        "yaml",
        "matplotlib",
        "tqdm",
        "cma",
        "sb3_contrib",
        "numba",
    ),
    "sweep": ("pandas", "arch", "tomli"),
    "ray": ("ray",),
}


def _extra_of(module: str | None) -> str | None:
    top = (module or "").partition(".")[0]
    return next((extra for extra, names in EXTRA_MODULES.items() if top in names), None)


@contextlib.contextmanager
def _needs_extra(command: str, extra: str | None = None) -> Iterator[None]:
    """An ImportError inside the block says how to get the missing module: from ``extra``
    if given (the block imports only that extra's modules), else from the extra that
    installs the module (:data:`EXTRA_MODULES`). Any other ImportError is one line."""
    try:
        yield
    except ImportError as exc:
        shadowed = shadowed_hint(exc.name or "")
        if shadowed:  # "baselines" itself is missing a name: another package of that name
            raise SystemExit(f"rlbasics {command}: {error_line(exc)}{shadowed}") from None
        which = extra or _extra_of(exc.name)
        if which is None:
            raise SystemExit(f"rlbasics: {error_line(exc)}") from None
        raise SystemExit(
            f"rlbasics {command} needs the {which} extra ({exc.name} is missing): "
            f"pip install -c constraints.txt -e '.[{which}]'"
        ) from None


def _write(path: Path, write: Callable[[Path], None]) -> None:
    """``baselines.files.atomic_write(path, write)``, with a failure (a full disk, a folder
    gone) as one line."""
    from baselines import files  # looked up at each call: tests replace atomic_write

    try:
        files.atomic_write(path, write)
    except OSError as exc:
        raise SystemExit(f"rlbasics: cannot write {path}: {error_line(exc)}") from None


def _writable(out: str) -> Path:
    from baselines.files import check_writable

    try:
        return check_writable(Path(out))
    except OSError as exc:
        raise SystemExit(f"rlbasics: {error_line(exc)}") from None


# ------------------------------------------------------------------------------ compare


#: Seeds ``compare --seeds`` runs at most (a batch's bound: baselines.batched.MAX_SEEDS).
MAX_SEEDS = 100_000


def seeds_type(text: str) -> list[int]:
    """``--seeds``: seeds and ranges separated by commas, ``0-99`` or ``0,3,7`` or ``0-4,9``:
    each a valid seed, each range ascending, no seed twice, at most :data:`MAX_SEEDS`
    (counted before any list is built)."""
    parts, total = [], 0
    for part in text.split(","):
        lo, dash, hi = part.strip().partition("-")
        try:
            a = seed_type(lo)
            b = seed_type(hi) if dash else a
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(
                f"seeds must be seeds and ranges separated by commas, e.g. 0-99 or 0,3,7 "
                f"({exc}), got {text!r}"
            ) from None
        if b < a:
            raise argparse.ArgumentTypeError(f"seeds: range {part.strip()!r} runs backwards")
        total += b - a + 1
        if total > MAX_SEEDS:
            raise argparse.ArgumentTypeError(
                f"seeds: more than {MAX_SEEDS:,} seeds in {text!r}: split them"
            )
        parts.append((a, b))
    seeds = [s for a, b in parts for s in range(a, b + 1)]
    if len(set(seeds)) < len(seeds):
        raise argparse.ArgumentTypeError(f"seeds: a seed is named twice in {text!r}")
    return seeds


def _compare_seeds(args: argparse.Namespace) -> int:
    """``compare --seeds``: a tabular learner's seeds in one batch (baselines.batched, each
    seed's result equal to its own run), any other learner's one after the other; with
    ``--out``, one folder per seed (``DIR/seed-<s>/``), each run on its own."""
    from baselines import compare
    from baselines.batched import BATCHED, batched_runs
    from baselines.files import to_json

    env_kwargs = dict(getattr(args, "env_kwarg", []))
    common = dict(
        timesteps=args.timesteps,
        hyperparams=args.hyperparams,
        eval_freq=args.eval_freq,
        tasks=args.tasks,
        gamma=args.gamma,
        env_kwargs=env_kwargs,
    )
    batched = args.algo in BATCHED and args.out is None and len(args.seeds) > 1
    with _needs_extra("compare"):
        try:
            if batched:
                from tqdm import tqdm

                bar = tqdm(desc=f"{len(args.seeds)} seeds in one batch", unit="step",
                           file=sys.stderr, disable=True if args.no_progress else None)  # fmt: skip

                def progress(steps: int, budget: int) -> None:
                    bar.total = budget
                    bar.update(max(steps - bar.n, 0))

                try:
                    results = batched_runs(
                        args.env_id, args.algo, args.seeds, progress=progress, **common
                    )
                finally:
                    bar.close()
            else:
                results = [
                    compare(
                        args.env_id,
                        algo=args.algo,
                        seed=seed,
                        out=None if args.out is None else Path(args.out) / f"seed-{seed}",
                        progress_bar=not args.no_progress,
                        **common,
                    )
                    for seed in args.seeds
                ]
        except (ValueError, TypeError, OSError, RuntimeError) as exc:
            raise SystemExit(f"rlbasics: {error_line(exc)}") from None
    if args.json:
        print(to_json([r.to_dict() for r in results], indent=2))
        return 0
    print(_seeds_table(args.seeds, results))
    if args.out:
        print(f"\nwrote {args.out}/: " + ", ".join(f"seed-{s}/" for s in args.seeds))
    return 0


def _seeds_table(seeds: list[int], results: list[Any]) -> str:
    """One line per seed (the metrics its kind has) and how many reached the optimum."""
    import numpy as np

    keys = [
        ("normalized_score", "score", "{:.4f}"),
        ("policy_agreement", "agreement", "{:.3f}"),
        ("value_error_max", "value err max", "{:.4g}"),
        ("return_greedy", "return (greedy)", "{:.4g}"),
    ]
    keys = [k for k in keys if any(r.metrics.get(k[0]) is not None for r in results)]
    head = ["seed", *(label for _, label, _ in keys), "optimal from"]
    rows = []
    for seed, r in zip(seeds, results, strict=True):
        cells = [str(seed)]
        for key, _, fmt in keys:
            v = r.metrics.get(key)
            cells.append("-" if v is None else fmt.format(v))
        cells.append("-" if r.steps_to_optimal is None else f"{r.steps_to_optimal:,}")
        rows.append(cells)
    widths = [max(len(c) for c in col) for col in zip(head, *rows, strict=True)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(cells, widths, strict=True))
             for cells in [head, *rows]]  # fmt: skip
    reached = sum(r.steps_to_optimal is not None for r in results)
    first = results[0]
    lines.append(f"\n{first.env_id}, {first.algo}: optimal to the end in {reached} of "
                 f"{len(results)} seeds")  # fmt: skip
    scores = [r.metrics.get("normalized_score") for r in results]
    if all(v is not None for v in scores):
        from baselines.report import iqm

        lines.append(f"normalised score: mean {np.mean(scores):.4f}, IQM {iqm(scores):.4f}, "
                     f"min {min(scores):.4f}")  # fmt: skip
    return "\n".join(lines)


def cmd_compare(args: argparse.Namespace) -> int:
    with _needs_extra("compare", "baselines"):
        from baselines import ALGOS, compare
        from baselines.files import to_json
    if args.algo not in ALGOS:
        raise SystemExit(f"rlbasics: unknown algo {args.algo!r}; known: {', '.join(ALGOS)}")
    if getattr(args, "seeds", None) is not None:
        return _compare_seeds(args)
    with _needs_extra("compare"):  # a learner's own imports: SB3, torch, PyYAML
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
                env_kwargs=dict(getattr(args, "env_kwarg", [])),  # `lq --method ppo`: none
            )
        except (ValueError, TypeError, OSError, RuntimeError) as exc:
            raise SystemExit(f"rlbasics: {error_line(exc)}") from None
    if args.json:
        print(to_json(result.to_dict(), indent=2))
        return 0
    print(result.report)
    print()
    print(result.summary())
    if result.env_kwargs:
        made = ", ".join(f"{k}={v!r}" for k, v in result.env_kwargs.items())
        print(f"env made with {made}")
    if args.out:
        names = sorted(p.name for p in Path(args.out).iterdir() if not p.name.startswith("."))
        files = [n for n in names if not n.startswith("task-")]
        if len(files) < len(names):
            files.append(f"task-<i>/ for {len(names) - len(files)} tasks")
        print(f"\nwrote {args.out}/: {', '.join(files)}")
    return 0


def _add_compare(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="train a learner and judge it against the exact truth")
    p.add_argument("env_id", help="e.g. RLBasics/GridWorld-v0")
    p.add_argument(
        "--algo",
        default="dqn",
        help="dqn (default), ppo, a2c (Stable-Baselines3), maskable-ppo, qrdqn (sb3-contrib), "
        "a tabular learner: mc, "
        "mc-every-visit, mc-es, mc-control, td0, n-step-td, sarsa, q-learning, q-learning-f, "
        "afterstate-td (tic-tac-toe), or reinforce (Géron's, torch; also on CartPole-v1)",
    )
    p.add_argument(
        "--timesteps",
        type=count_type("timesteps"),
        default=None,
        help="training budget (default: the shipped hyperparameters' n_timesteps; "
        "reinforce: the most its updates take)",
    )
    seed = p.add_mutually_exclusive_group()
    seed.add_argument("--seed", type=seed_type, default=0)
    seed.add_argument(
        "--seeds",
        type=seeds_type,
        default=None,
        metavar="SEEDS",
        help="several seeds, e.g. 0-99 or 0,3,7: a table of their results (--json: a list, "
        "one object per seed); a tabular learner runs them in one batch, each seed's result "
        "equal to its own run",
    )
    p.add_argument(
        "--gamma",
        type=gamma_type,
        default=None,
        help="discount the learner trains with and is judged under (default: the env's "
        "textbook gamma; needed for gymnasium's toy_text envs, e.g. FrozenLake-v1)",
    )
    p.add_argument(
        "--out",
        default=None,
        help="directory for the model, result.json, report and PNG figures (--seeds: one "
        "folder per seed, DIR/seed-<s>/)",
    )
    p.add_argument(
        "--hyperparams",
        default=None,
        metavar="FILE",
        help="an rl-zoo3 YAML file (default: baselines/hyperparams/ALGO.yml)",
    )
    p.add_argument(
        "--eval-freq",
        type=count_type("eval_freq"),
        default=None,
        help="steps between exact evaluations (default: budget / 50)",
    )
    p.add_argument(
        "--tasks",
        type=count_type("tasks"),
        default=None,
        help="bandit envs: independent tasks, a fresh agent on each (default 20)",
    )
    _add_env_kwarg(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_compare)


def _add_env_kwarg(p: argparse.ArgumentParser) -> None:
    """``-k/--env-kwarg KEY=VALUE``, read as ``rlbasics solve -k`` reads it."""
    p.add_argument(
        "-k",
        "--env-kwarg",
        type=parse_kwarg,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="env keyword argument (repeatable; VALUE a Python literal), e.g. "
        'step_reward=-2 or \'desc=["S..+", "...-"]\' (rlbasics envs lists each env\'s)',
    )


# ------------------------------------------------------------------------------- bandit


def _bandit_record(args: argparse.Namespace, data: Any) -> dict[str, Any]:
    """figure-N.json: the arguments, every curve and every parameter sweep's points."""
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
    return {
        "figure": args.figure,
        "runs": args.runs,
        "steps": args.steps,
        "seed": args.seed,
        "best_average_reward": data.best_average_reward,
        "curves": curves,
        "sweeps": sweeps,
    }


def cmd_bandit(args: argparse.Namespace) -> int:
    with _needs_extra("bandit", "baselines"):
        from tqdm import tqdm

        from baselines import plots
        from baselines.bandits import figure_table, reproduce_figure
        from baselines.files import to_json

    out = _writable(args.out)
    bar = None

    def progress(total: int) -> Callable[..., Any]:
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
        raise SystemExit(f"rlbasics: {error_line(exc)}") from None
    if bar is not None:
        bar.close()
    png, js = out / f"figure-{args.figure}.png", out / f"figure-{args.figure}.json"
    _write(png, lambda p: plots.bandit_figure(data, p))
    text = to_json(_bandit_record(args, data), indent=1)
    _write(js, lambda p: p.write_text(text + "\n"))
    print(figure_table(data))
    print(f"\nwrote {png} and {js} ({args.runs} runs x {args.steps} steps)")
    return 0


def _add_bandit(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bandit", help="draw Sutton & Barto's Figures 2.2-2.6 (10-armed testbed)")
    p.add_argument("--figure", required=True, choices=("2.2", "2.3", "2.4", "2.5", "2.6"))
    p.add_argument(
        "--runs", type=count_type("runs"), default=2000, help="independent tasks (book: 2000)"
    )
    p.add_argument(
        "--steps", type=count_type("steps"), default=1000, help="pulls per task (book: 1000)"
    )
    p.add_argument("--seed", type=seed_type, default=0)
    p.add_argument("--out", default=".", help="directory for figure-N.png and figure-N.json")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_bandit)


# ------------------------------------------------------------------------------- figure


def cmd_figure(args: argparse.Namespace) -> int:
    if args.figure == "reinforce":
        return _figure_reinforce(args)
    if args.iterations is not None:
        raise SystemExit("rlbasics figure: --iterations is for the reinforce figure")
    args.env = args.env or "RLBasics/ThreeStateMDP-v0"
    with _needs_extra("figure", "baselines"):
        from baselines import plots
        from baselines.files import jsonable, to_json
        from baselines.geron import error_curves
    out = _writable(args.out)
    try:
        data = error_curves(
            args.env,
            sweeps=args.sweeps,
            steps=args.steps,
            seed=args.seed,
            dqn=not args.no_dqn,
            dqn_steps=args.dqn_steps,
            gamma=args.gamma,
            env_kwargs=dict(args.env_kwarg),
        )
    except (ValueError, TypeError, OSError, RuntimeError) as exc:
        raise SystemExit(f"rlbasics: {error_line(exc)}") from None
    except ImportError as exc:  # DQN's curve needs SB3
        raise SystemExit(
            f"rlbasics figure: the DQN curve needs the baselines extra ({exc.name} is "
            "missing): pip install -c constraints.txt -e '.[baselines]', or --no-dqn"
        ) from None
    stem = f"figure-{args.figure}"
    _write(out / f"{stem}.png", lambda p: plots.error_curves_figure(data, p))
    curves = [data.sweeps, *data.learners]
    table = {
        "env_id": data.env_id,
        **({"env_kwargs": data.env_kwargs} if data.env_kwargs else {}),
        "gamma": data.gamma,
        "Q_star": data.Q_star.tolist(),  # an unavailable action's -inf: null
        "curves": [
            {
                "label": c.label,
                "x": c.x,
                "error": c.error,
                "params": {k: jsonable(v) for k, v in c.params.items()},
            }
            for c in curves
        ],
    }
    text = to_json(table, indent=2)
    _write(out / f"{stem}.json", lambda p: p.write_text(text + "\n"))
    made = ", ".join(f"{k}={v!r}" for k, v in data.env_kwargs.items())
    print(f"{data.env_id}{f' ({made})' if made else ''}  γ = {data.gamma}: max |Q̂ − q*| (exact q*)")
    for c in curves:
        unit = "sweeps" if c is data.sweeps else "steps"
        print(f"  {c.label:40s} {c.error[-1]:10.4g} after {c.x[-1]} {unit}")
    print(f"wrote {out}/: {stem}.png, {stem}.json")
    return 0


def _figure_reinforce(args: argparse.Namespace) -> int:
    """figure-reinforce.png/.json: Géron's REINFORCE (compare --algo reinforce) and SB3's
    PPO (its defaults, γ = 0.99) on the same number of environment steps: the mean
    training return of every 10 episodes against steps."""
    with _needs_extra("figure", "baselines"):
        from baselines import compare, plots
        from baselines.files import to_json
        from baselines.training import sb3_training_returns
    env_id = args.env or "CartPole-v1"
    out = _writable(args.out)
    hyperparams = {} if args.iterations is None else {"n_iterations": args.iterations}
    try:
        result = compare(
            env_id, algo="reinforce", seed=args.seed, hyperparams=hyperparams,
            env_kwargs=dict(args.env_kwarg),
        )  # fmt: skip
        reinforce_curve = (
            [r["timesteps"] for r in result.curve],
            [r["return_train"] for r in result.curve],
        )
        ppo_curve = sb3_training_returns(
            "ppo", env_id, result.timesteps_trained, seed=args.seed,
            env_kwargs=result.env_kwargs,
        )  # fmt: skip
    except (ValueError, TypeError, OSError, RuntimeError) as exc:
        raise SystemExit(f"rlbasics: {error_line(exc)}") from None
    n = result.hyperparams["n_iterations"]
    curves = {
        f"REINFORCE (Géron's: {n} updates,\nγ = {result.gamma}, Nadam 0.01)": reinforce_curve,
        "SB3 PPO (its defaults, γ = 0.99)": ppo_curve,
    }
    m = result.metrics
    title = (
        f"{env_id}: mean return of each 10 training episodes, "
        f"{result.timesteps_trained} steps each, seed {args.seed}"
    )
    stem = "figure-reinforce"
    _write(
        out / f"{stem}.png",
        lambda p: plots.reinforce_ppo_figure(
            curves, p, title=title, return_max=m["return_max"],
            cap=result.hyperparams["n_max_steps"],
        ),
    )  # fmt: skip
    table = {
        "env_id": env_id,
        "seed": args.seed,
        "steps": result.timesteps_trained,
        "curves": [{"label": k, "x": x, "return": y} for k, (x, y) in curves.items()],
        "reinforce": {k: m[k] for k in ("return_greedy", "return_stochastic", "return_max")},
    }
    text = to_json(table, indent=2)
    _write(out / f"{stem}.json", lambda p: p.write_text(text + "\n"))
    print(f"{title} (the last point of each curve)")
    for name, (x, y) in zip(("REINFORCE", "SB3 PPO"), curves.values(), strict=True):
        print(f"  {name:10s} {f'{y[-1]:.1f} at step {x[-1]}' if y else 'no 10 episodes ended'}")
    print(
        f"  REINFORCE evaluated: greedy {m['return_greedy']:.1f}, stochastic "
        f"{m['return_stochastic']:.1f} of at most {m['return_max']:g} "
        f"({m['eval_episodes']} episodes each)"
    )
    print(f"wrote {out}/: {stem}.png, {stem}.json")
    return 0


def _add_figure(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "figure",
        help="Géron's Figure 18-9: exact error of Q-value iteration, Q-learning and DQN; "
        "reinforce: Géron's REINFORCE beside SB3 PPO on CartPole",
    )
    p.add_argument("figure", choices=("18-9", "reinforce"))
    p.add_argument(
        "--env",
        default=None,
        help="18-9: any tabular RLBasics env (default RLBasics/ThreeStateMDP-v0); "
        "reinforce: an env with Discrete actions (default CartPole-v1)",
    )
    p.add_argument(
        "--iterations",
        type=count_type("iterations"),
        default=None,
        help="reinforce: REINFORCE's updates (Géron: 150); PPO gets as many steps",
    )
    p.add_argument(
        "--sweeps",
        type=count_type("sweeps"),
        default=50,
        help="Q-value iteration sweeps (Géron: 50)",
    )
    p.add_argument(
        "--steps",
        type=count_type("steps"),
        default=10_000,
        help="Q-learning steps (Géron: 10,000)",
    )
    p.add_argument(
        "--dqn-steps",
        type=count_type("dqn_steps"),
        default=None,
        help="DQN budget (default: shipped)",
    )
    p.add_argument("--no-dqn", action="store_true", help="leave DQN out (no SB3 needed)")
    p.add_argument("--seed", type=seed_type, default=0)
    p.add_argument(
        "--gamma",
        type=gamma_type,
        default=None,
        help="discount (default: the env's textbook gamma; needed for toy_text envs)",
    )
    _add_env_kwarg(p)
    p.add_argument("--out", default=".", help="directory for figure-NAME.png and .json")
    p.set_defaults(func=cmd_figure)


# ----------------------------------------------------------------------------------- lq


def _print_lq(summaries: dict[str, dict[str, Any]]) -> None:
    first = next(iter(summaries.values()))
    print(
        f"deck 001's LQ system, T = 50: J* = {first['J_star']:.4f} (Riccati, time-varying); "
        f"best stationary θ* = ({first['theta_star_stationary'][0]:.5f}, "
        f"{first['theta_star_stationary'][1]:.5f}), J = {first['J_star_stationary']:.4f}"
    )
    for label, m in summaries.items():
        if m["diverged_at"] is not None or not math.isfinite(m["J"]):
            at = m["diverged_at"] if m["diverged_at"] is not None else m["iterations"]
            print(f"  {label:44s} diverged at update {at}")
            continue
        k = m["iterations_to_1pct"]
        print(
            f"  {label:44s} θ = ({m['theta'][0]:+.5f}, {m['theta'][1]:+.5f})  J = {m['J']:.4f}"
            f"  J*/J = {m['normalized_score']:.4f}  within 1% of J* at update "
            + ("never" if k is None else str(k))
        )


def cmd_lq(args: argparse.Namespace) -> int:
    with _needs_extra("lq", "baselines"):
        from baselines import plots
        from baselines.files import to_json
        from baselines.lq import run_variants
        from rl_envs.solvers import lq_solve
    if args.method == "ppo":
        args.env_id, args.algo, args.hyperparams, args.eval_freq, args.tasks, args.gamma = (
            "RLBasics/LinearQuadratic-v0", "ppo", None, None, None, None
        )  # fmt: skip
        args.timesteps = args.iterations
        return cmd_compare(args)
    system = LQSystem()
    try:
        runs = run_variants(args.method, iterations=args.iterations, seed=args.seed)
    except ValueError as exc:
        raise SystemExit(f"rlbasics: {error_line(exc)}") from None
    summaries = {label: run.summary() for label, run in runs.items()}
    out = None
    if args.out:
        out = _writable(args.out)
        png, js = out / f"lq-{args.method}.png", out / f"lq-{args.method}.json"
        optimum = lq_solve(system, horizon=50)  # the runs' horizon (baselines.lq)
        _write(png, lambda p: plots.lq_figure(runs, optimum, p))
        curves = {
            label: {**summaries[label], "J_curve": run.J.tolist(), "thetas": run.thetas.tolist()}
            for label, run in runs.items()
        }
        text = to_json(curves, indent=1)
        _write(js, lambda p: p.write_text(text + "\n"))
    if args.json:
        print(to_json(summaries, indent=2))
        return 0
    _print_lq(summaries)
    if out is not None:
        print(f"\nwrote {out}/lq-{args.method}.png and lq-{args.method}.json")
    return 0


def _add_lq(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "lq", help="deck 001's learners on the LQ system against the Riccati optimum"
    )
    p.add_argument("--method", required=True, choices=("reinforce", "es", "cma", "ppo"))
    p.add_argument(
        "--iterations",
        type=count_type("iterations"),
        default=None,
        help="updates (ppo: environment steps); default: the method's own",
    )
    p.add_argument("--seed", type=seed_type, default=0)
    p.add_argument("--out", default=None, help="directory for the figure and the JSON curves")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (ppo)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_lq)


# -------------------------------------------------------------------------------- sweep


def _dry_run(args: argparse.Namespace, sweep: Any, store: Path) -> int:
    """The sweep's own plan: what it would refuse, move, replace and run."""
    from baselines.sweep import plan_sweep

    try:
        plan = plan_sweep(sweep, store)
    except (OSError, RuntimeError) as exc:
        raise SystemExit(f"rlbasics: the sweep would refuse: {error_line(exc)}") from None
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


def cmd_sweep(args: argparse.Namespace) -> int:
    with _needs_extra("sweep", "baselines"):
        from baselines.sweep import DEFAULT_ROOT, SweepError, load_sweep, run_sweep
    try:
        sweep = load_sweep(args.file)
    except SweepError as exc:
        raise SystemExit(f"rlbasics: {error_line(exc)}") from None
    store = Path(args.out) if args.out else DEFAULT_ROOT / sweep.name
    if args.dry_run:
        return _dry_run(args, sweep, store)
    start = time.perf_counter()

    def stop(signum: int, frame: Any) -> None:  # `kill`: stop as Ctrl-C does, store intact
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        with _needs_extra("sweep"):  # the progress bar's tqdm, the ray backend's Ray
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
    except (ValueError, OSError, RuntimeError) as exc:
        raise SystemExit(f"rlbasics: {error_line(exc)}") from None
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


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep", help="run envs x algos x seeds from a TOML file into a resumable store"
    )
    p.add_argument("file", help="the sweep file (see baselines/sweep/ or the README)")
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local: a process per core (default); ray: Ray tasks",
    )
    p.add_argument(
        "--address",
        default=None,
        help="ray: ray://HOST:10001 (Ray Client), HOST:6379 (on a cluster node) or auto; "
        "default: a Ray instance on this machine",
    )
    p.add_argument(
        "--workers",
        type=count_type("workers"),
        default=None,
        help="local processes (default: cores)",
    )
    p.add_argument("--out", default=None, help="the store (default: runs/<the file's name>)")
    p.add_argument("--dry-run", action="store_true", help="list the runs, run none")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)


# ------------------------------------------------------------------------------- report


def cmd_report(args: argparse.Namespace) -> int:
    with _needs_extra("report", "sweep"):
        import arch.bootstrap  # noqa: F401  (checked here, used by the report)
        import pandas  # noqa: F401

        from baselines.report import write_report
    with _needs_extra("report"):  # the plots' matplotlib
        try:
            report = write_report(
                args.store, out=args.out, reps=args.reps, seed=args.seed, plots=not args.no_plots
            )
        except (ValueError, OSError) as exc:
            raise SystemExit(f"rlbasics: {error_line(exc)}") from None
    if args.json:
        print(report.summary.to_json(orient="records", indent=2))
        for name, why in report.skipped:  # never silent: stdout stays pure JSON
            print(f"rlbasics: skipped {name}: {why}", file=sys.stderr)
        return 0
    print(report.text)
    print(f"\nwrote {report.out}/: {', '.join(p.name for p in report.files)}")
    return 0


def _add_report(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="IQM, bootstrap CIs and plots of a sweep's store")
    p.add_argument("store", help="a sweep's store, e.g. runs/my-sweep")
    p.add_argument("--out", default=None, help="where to write (default: STORE/report)")
    p.add_argument(
        "--reps",
        type=count_type("reps"),
        default=10_000,
        help="bootstrap resamples (default 10,000)",
    )
    p.add_argument("--seed", type=seed_type, default=0, help="seeds the bootstrap")
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.add_argument("--json", action="store_true", help="print the summary table as JSON")
    p.set_defaults(func=cmd_report)


# -------------------------------------------------------------------------- hyperparams


def _shipped_algos() -> list[str]:
    """The learners with a shipped hyperparameter file, from the files there."""
    from importlib import resources

    folder = resources.files("baselines") / "hyperparams"
    return sorted(p.name.removesuffix(".yml") for p in folder.iterdir() if p.name.endswith(".yml"))


def cmd_hyperparams(args: argparse.Namespace) -> int:
    shipped = _shipped_algos()
    if args.algo not in shipped:
        raise SystemExit(
            f"rlbasics: no shipped hyperparameter file for algo {args.algo!r}; shipped: "
            f"{', '.join(shipped)}"
        )
    with _needs_extra("hyperparams", "baselines"):  # PyYAML
        import yaml

        from baselines.config import hyperparams_file
    path = hyperparams_file(args.algo)
    if args.path:
        print(path)
        return 0
    if args.env is None:
        print(path.read_text(encoding="utf-8"), end="")
        return 0
    table = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    if args.env not in table:
        raise SystemExit(
            f"rlbasics: {path.name} has no entry for env {args.env!r}; it has: {', '.join(table)}"
        )
    print(yaml.safe_dump({args.env: table[args.env]}, sort_keys=False), end="")
    return 0


def _add_hyperparams(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "hyperparams", help="the shipped hyperparameters of a learner (an rl-zoo3 YAML file)"
    )
    p.add_argument("algo", help="a learner with a shipped file, e.g. dqn or ppo")
    which = p.add_mutually_exclusive_group()
    which.add_argument(
        "--path",
        action="store_true",
        help="print the file's path only (for rl-zoo3's -conf, or compare --hyperparams)",
    )
    which.add_argument(
        "--env", default=None, metavar="ID", help="print this env's entry only, as YAML"
    )
    p.set_defaults(func=cmd_hyperparams)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add compare, bandit, figure, lq, sweep, report and hyperparams to ``rlbasics``'s
    subparsers (the ``rlbasics.commands`` entry point ``learners``). Imports nothing: each
    command imports its extra's modules when it runs."""
    for add in (
        _add_compare,
        _add_bandit,
        _add_figure,
        _add_lq,
        _add_sweep,
        _add_report,
        _add_hyperparams,
    ):
        add(subparsers)
