"""PNG figures of comparisons, sweeps and the bandit testbed (matplotlib, headless).

The figure layer draws what it is given — comparisons, testbed and LQ runs, and the
statistics :mod:`baselines.report` computed — and computes no statistics and solves
nothing itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import FuncFormatter

from baselines.bandits import FigureData
from baselines.lq import LQRun
from baselines.truth import Judgement, TabularTruth
from rl_envs.solvers import LQSolution

if TYPE_CHECKING:
    from baselines.comparison import Comparison
    from baselines.geron import ErrorCurves
    from baselines.report import ScoreDistribution


def _save_figure(fig: plt.Figure, path: Path, *, layout: bool = True) -> None:
    """Every figure is written the same way: tight layout (unless ``layout`` is False: a
    colour bar shared by several axes), PNG at 110 dpi cropped to what is drawn (legends
    outside the axes included), then closed."""
    if layout:
        fig.tight_layout()
    fig.savefig(path, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)


#: Per env class, the cell characters of its ``desc`` marked on the value pictures, and how.
_MARKERS = {
    "GridWorldEnv": {"A": "A", "a": "A′", "B": "B", "b": "B′"},
    "CliffRoomEnv": {"S": "S", "G": "G", "R": "red"},
    "RobotRoomEnv": {"S": "S", "+": "exit", "-": "exit"},
}
#: Exits whose value is shown as their reward (the env keyword argument that sets it): the
#: episode ends on entering them, so V there is 0, but the book's picture shows the reward.
_EXIT_REWARDS = {"RobotRoomEnv": {"+": "goal_reward", "-": "pit_reward"}}


def env_title(env_id: str, env_kwargs: dict | None = None) -> str:
    """``ENV_ID``, with the env keyword arguments it was made with (a student's map is named
    on its figures; a long value is cut at 40 characters)."""
    if not env_kwargs:
        return env_id
    shown = [f"{k}={v!r}" for k, v in env_kwargs.items()]
    return f"{env_id} (" + ", ".join(s if len(s) <= 40 else s[:39] + "…" for s in shown) + ")"


def run_title(result: Comparison) -> str:
    """``ENV_ID (KWARGS)  ALGO  seed N`` (:func:`env_title`)."""
    return f"{env_title(result.env_id, result.env_kwargs)}  {result.algo}  seed {result.seed}"


def _env_kwarg(env, name: str) -> float:
    """The value ``env`` was built with for keyword ``name``: its spec's, else the default."""
    import inspect

    spec = getattr(env, "spec", None)
    if spec is not None and name in (spec.kwargs or {}):
        return float(spec.kwargs[name])
    return float(inspect.signature(type(env).__init__).parameters[name].default)


def exit_rewards(env) -> dict[int, float]:
    """``state -> reward`` of the exits a value picture shows by their reward."""
    names = _EXIT_REWARDS.get(type(env).__name__, {})
    chars = env.layout.chars
    return {int(s): _env_kwarg(env, names[c]) for s, c in enumerate(chars) if c in names}


def _shown_values(env, values: np.ndarray) -> np.ndarray:
    """``values`` with every exit of :func:`exit_rewards` replaced by its reward."""
    shown = np.array(values, dtype=float)
    for s, reward in exit_rewards(env).items():
        shown[s] = reward
    return shown


def _heatmap(
    ax,
    truth: TabularTruth,
    values: np.ndarray,
    actions: np.ndarray,
    title: str,
    wrong: np.ndarray | None = None,
    limits: tuple[float, float] | None = None,
):
    """Values as colours (on the colour scale ``limits``), actions as arrows (or words, for
    envs whose actions are not moves), walls grey, the env's special cells
    (:data:`_MARKERS`) named in their corner; ``wrong`` (``(S,)`` bool) cells framed in red."""
    env = truth.env
    shown = _shown_values(env, values)
    grid = env.to_grid(shown)
    finite = grid[np.isfinite(grid)]
    low, high = limits if limits is not None else (finite.min(), finite.max())
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.45")  # walls grey
    im = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=low, vmax=high)
    model = env.model
    words = model.action_names is not None and env.action_symbols != "↑→↓←"
    symbols = np.array(list(model.action_names if words else env.action_symbols))
    markers = _MARKERS.get(type(env).__name__, {})
    exits = exit_rewards(env)
    for s, (r, c) in enumerate(env.layout.cells):
        if s in exits:
            label, number = "", f"{exits[s]:+g}"
        else:
            sep = ", " if words else ""
            label = "·" if model.terminal[s] else sep.join(symbols[actions[s]])
            number = f"{values[s] + 0.0:.2f}"  # + 0.0: a -0.0 prints as 0.00
        if model.state_names is not None and words:  # no grid: the state's name
            label = f"{model.state_names[s]}: {label}"
        ax.text(c, r + 0.08, f"{label}\n{number}", ha="center", va="center", fontsize=8,
                color="white")  # fmt: skip
        char = env.layout.chars[s]
        if char in markers:
            ax.text(c - 0.44, r - 0.42, markers[char], ha="left", va="top", fontsize=8,
                    fontweight="bold", color="#ff6666" if char == "R" else "white",
                    gid=f"marker:{markers[char]}")  # fmt: skip
        if char == "R" and "R" in markers:  # a red (penalty) cell: hatched in red
            ax.add_patch(plt.Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, ec="#ff6666",
                                       hatch="//", lw=0))  # fmt: skip
        if wrong is not None and wrong[s]:
            ax.add_patch(
                plt.Rectangle((c - 0.46, r - 0.46), 0.92, 0.92, fill=False, ec="red", lw=2)
            )
    for r, c in zip(*np.nonzero(np.isnan(grid)), strict=True):  # walls
        ax.text(c, r, "wall", ha="center", va="center", fontsize=7, color="0.85")
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    return im


def values_figure(
    truth: TabularTruth, judgement: Judgement, path: Path, title: str | None = None
) -> None:
    """Exact V* with every optimal action, beside the learned values with the greedy action,
    on one colour scale (the panels compare); ``title`` above them (e.g. :func:`run_title`)."""
    a = judgement.arrays
    if "evaluates" in a:  # a prediction learner: v_π of the evaluated policy vs V̂
        acts = a["evaluates"] > 0
        panels = [
            ("v_π (exact), π's actions", a["V_pi"], acts, None),
            ("learned V̂", a["V_hat"], acts, None),
        ]
        return _panels(truth, panels, path, "value: v_π (exact), V̂ (learned)", title)
    greedy = a["greedy_mask"]
    # a state is wrong when its greedy set holds an action that is not optimal
    wrong = (greedy & ~truth.solution.optimal_actions).any(axis=1) & ~truth.model.terminal
    optimal = truth.solution.optimal_actions
    panels = [("V* and all optimal actions (exact)", a["V_star"], optimal, None)]
    label = "greedy actions (all tied maxima;\nred: a non-optimal one among them)"
    names = ["V* (exact)"]
    if "V_hat" in a:
        panels.append((f"learned V̂, {label}", a["V_hat"], greedy, wrong))
        names.append("V̂ (learned)")
    if "V_pi" in a:
        panels.append((f"exact V^π of the learned policy,\n{label}", a["V_pi"], greedy, wrong))
        names.append("V^π (exact)")
    _panels(truth, panels, path, "value: " + ", ".join(names), title)


def exact_values_figure(truth: TabularTruth, path: Path) -> None:
    """The exact V* of an env with every optimal action: the V* panel of
    :func:`values_figure` alone (the docs' env pages)."""
    panel = ("V* and all optimal actions (exact)", truth.solution.V, truth.solution.optimal_actions)
    _panels(truth, [(*panel, None)], path, f"V* (exact, γ = {truth.gamma:g})")


def _panels(
    truth: TabularTruth, panels: list, path: Path, cbar_label: str, title: str | None = None
) -> None:
    """The panels side by side on one colour scale, with one labelled colour bar."""
    rows, cols = truth.env.layout.shape
    shown = np.concatenate([_shown_values(truth.env, p[1]) for p in panels])
    shown = shown[np.isfinite(shown)]
    limits = (float(shown.min()), float(shown.max()))
    fig, axes = plt.subplots(1, len(panels), figsize=(3.4 * len(panels) + 0.8,
                                                      0.6 + 3.2 * rows / cols))  # fmt: skip
    axes = np.atleast_1d(axes)
    for ax, (name, values, actions, wrong) in zip(axes, panels, strict=True):
        im = _heatmap(ax, truth, values, actions, name, wrong, limits)
    bar = fig.colorbar(im, ax=list(axes), shrink=0.8)
    bar.set_label(cbar_label + (" (one scale)" if len(panels) > 1 else ""), fontsize=8)
    if title is not None:
        fig.suptitle(title, fontsize=9)
    _save_figure(fig, path, layout=False)


def _outside_legend(ax, **kwargs) -> None:
    """The axes' legend to the right of it, where it covers no curve."""
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
              **kwargs)  # fmt: skip


def _legend_below(ax, **kwargs) -> None:
    """The axes' legend under it (below its x label), for panels side by side."""
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), borderaxespad=0.0,
              **kwargs)  # fmt: skip


def _series(result: Comparison, key: str) -> tuple[list[int], list[float]] | None:
    """``(steps, values)`` of a curve metric, or None when no row has a number for it."""
    rows = [r for r in result.curve if r.get(key) is not None]
    if not rows:
        return None
    return [r["timesteps"] for r in rows], [float(r[key]) for r in rows]


def _error_labels(result: Comparison) -> dict[str, str]:
    """What each value-error key of the curve measures: against V* for a Q learner (max_a Q̂
    estimates V*), against the exact V^π of its own policy for an actor-critic."""
    row = result.curve[0]
    target = "V^π" if "normalized_score_stochastic" in row and "q_error_max" not in row else "V*"
    return {
        "value_error_max": f"max |V̂ − {target}|, all states",
        "value_error_mean": f"mean |V̂ − {target}|, all states",
        "value_error_on_policy_max": f"max |V̂ − {target}| on its own path",
        "control_error_max": "max |u(x) − u*(x)|",
    }


def curve_figure(result: Comparison, path: Path) -> None:
    """Against training steps, each on its own axes: the exact normalised score (optimum and
    uniform random as lines), the policy agreement (over all states and over the states the
    greedy policy reaches: the on-policy numbers, which for tic-tac-toe are the ones that
    matter), and the value errors ``|V̂ − V*|`` (or ``|V̂ − V^π|``, ``|u − u*|``)."""
    if result.kind == "rollout":  # no exact model: returns of episodes
        return_curve_figure(result, path)
        return
    first = result.curve[0]
    if "normalized_score" not in first:  # a prediction learner: no policy to score
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 5), sharex=True)
        steps = [row["timesteps"] for row in result.curve]
        top.semilogy(steps, [max(r["value_error_relative"], 1e-12) for r in result.curve])
        top.axhline(0.01, color="k", lw=0.8, ls="--", label="1% of max |v_π|")
        top.set_ylabel("max |V̂ − v_π| / max |v_π|")
        _outside_legend(top)
        panels = [top]
        for key, label in (("value_error_max", "max |V̂ − v_π|"),
                           ("value_error_mean", "mean |V̂ − v_π|")):  # fmt: skip
            if (series := _series(result, key)) is not None:
                bottom.semilogy(series[0], np.maximum(series[1], 1e-12), label=label)
        bottom.set_ylabel("|V̂ − v_π|")
        _outside_legend(bottom)
        panels.append(bottom)
    else:
        has_agreement = _series(result, "policy_agreement") is not None
        labels = _error_labels(result)
        errors = [k for k in labels if _series(result, k) is not None]
        rows = 1 + has_agreement + bool(errors)
        fig, axes = plt.subplots(rows, 1, figsize=(7.5, 2.4 * rows + 0.4), sharex=True)
        panels = list(np.atleast_1d(axes))
        _score_panel(panels[0], result)
        if has_agreement:
            _agreement_panel(panels[1], result)
        if errors:
            ax = panels[-1]
            for key in errors:
                x, y = _series(result, key)
                # all states wide and pale beneath, so that an equal on-path line shows on it
                style = ({"lw": 3.5, "alpha": 0.45} if key.endswith("error_max")
                         else {"lw": 1.4, "ls": "--" if "mean" in key else "-"})  # fmt: skip
                ax.semilogy(x, np.maximum(y, 1e-12), label=labels[key], **style)
            ax.set_ylabel("|u − u*|" if errors == ["control_error_max"] else "value error")
            _outside_legend(ax)
    panels[0].set_title(run_title(result), fontsize=9)
    panels[-1].set_xlabel("environment steps")
    _save_figure(fig, path)


def return_curve_figure(result: Comparison, path: Path) -> None:
    """An env without an exact model (CartPole): each update's mean training return
    against environment steps, the training episodes' cap and the most an evaluation
    episode can earn as lines, and the final greedy and stochastic evaluations (mean ± one
    standard error over the seeded episodes) as points at the last step."""
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    steps = [r["timesteps"] for r in result.curve]
    ax.plot(steps, [r["return_train"] for r in result.curve], lw=1.4,
            label="mean return of each update's\ntraining episodes")  # fmt: skip
    cap = result.hyperparams.get("n_max_steps")
    if cap is not None:
        ax.axhline(cap, color="grey", lw=0.8, ls=":", label=f"training episodes cut at {cap} steps")
    m = result.metrics
    if m.get("return_max") is not None:
        ax.axhline(m["return_max"], color="k", lw=0.8, ls="--",
                   label=f"most an episode earns ({m['return_max']:g})")  # fmt: skip
    x = steps[-1] if steps else 0
    for name, marker in (("greedy", "o"), ("stochastic", "s")):
        ax.errorbar([x], [m[f"return_{name}"]], yerr=[m[f"return_{name}_se"]], fmt=marker,
                    capsize=3, label=f"{name} policy: mean ± s.e. of\n"
                    f"{m['eval_episodes']} evaluation episodes")  # fmt: skip
    ax.set_ylim(bottom=0)
    _steps_in_thousands(ax)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("return (undiscounted)")
    ax.set_title(run_title(result), fontsize=9)
    _outside_legend(ax)
    _save_figure(fig, path)


def _steps_in_thousands(ax) -> None:
    """Environment steps on the x axis as 25k, 50k, ... (six-digit labels run together)."""
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k" if x else "0"))


def reinforce_ppo_figure(
    curves: dict[str, tuple[list[int], list[float]]],
    path: Path,
    *,
    title: str,
    return_max: float | None = None,
    cap: int | None = None,
) -> None:
    """Learning curves side by side on the same budget: per label, the mean training
    return against environment steps (REINFORCE: per update; SB3 PPO: per rollout), with
    the training cap and the most an episode earns as lines."""
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    for label, (x, y) in curves.items():
        ax.plot(x, y, lw=1.4, label=label)
    if cap is not None:
        ax.axhline(cap, color="grey", lw=0.8, ls=":", label=f"REINFORCE's episodes cut at {cap}")
    if return_max is not None:
        ax.axhline(return_max, color="k", lw=0.8, ls="--",
                   label=f"most an episode earns ({return_max:g})")  # fmt: skip
    ax.set_ylim(bottom=0)
    _steps_in_thousands(ax)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean training return")
    ax.set_title(title, fontsize=9)
    _outside_legend(ax)
    _save_figure(fig, path)


def _score_panel(top, result: Comparison) -> None:
    for key, label in (("normalized_score", "greedy policy"),
                       ("normalized_score_stochastic", "stochastic policy")):  # fmt: skip
        if (series := _series(result, key)) is not None:
            top.plot(*series, label=label)
    top.axhline(1.0, color="k", lw=0.8, ls="--", label="optimum (exact)")
    top.axhline(0.0, color="grey", lw=0.8, ls=":", label="uniform random")
    lq = "control_error_max" in result.curve[0]  # the LQ system: the score is J*/J
    top.set_ylabel("J*/J (exact)" if lq else "normalised score\n(exact)")
    top.set_ylim(bottom=max(-1.0, min(0.0, top.get_ylim()[0])), top=1.05)
    _outside_legend(top)


def _agreement_panel(ax, result: Comparison) -> None:
    # all states wide and pale beneath, so that an equal on-path line shows on it
    ax.plot(*_series(result, "policy_agreement"), lw=3.5, alpha=0.45, label="all states")
    if (series := _series(result, "policy_agreement_on_policy")) is not None:
        ax.plot(*series, lw=1.4, label="on its own path\n(states the greedy policy reaches)")
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_ylim(-0.02, 1.05)
    ax.set_ylabel("policy agreement\n(fraction of states)")
    _outside_legend(ax)


_PANEL_LABELS = {
    "average_reward": "average reward",
    "optimal_action": "% optimal action",
    "overall_average_reward": "average reward over all steps",
}


def _power_of_two(value: float) -> str:
    """A power of 2 as the book writes it on Figure 2.6's axis: 1/128 … 1/2, 1, 2, 4."""
    if value >= 1:
        return f"{value:g}"
    return f"1/{1 / value:g}"


def bandit_figure(data: FigureData, path: Path) -> None:
    """Sutton & Barto's Figures 2.2–2.6 with the exact best average reward as a line."""
    spec = data.spec
    fig, axes = plt.subplots(len(spec.panels), 1, figsize=(9, 3.4 * len(spec.panels)))
    axes = np.atleast_1d(axes)
    best = data.best_average_reward
    for ax, panel in zip(axes, spec.panels, strict=True):
        if panel == "overall_average_reward":  # the parameter study, on a log2 axis
            for family, points in data.sweeps.items():
                x = [v for v, _ in points]
                y, se = zip(*(r.overall_average_reward for _, r in points), strict=True)
                ax.errorbar(x, y, yerr=se, marker="o", ms=3, capsize=2, label=family)
            ax.set_xscale("log", base=2)
            values = sorted({v for points in data.sweeps.values() for v, _ in points})
            ax.set_xticks(values, [_power_of_two(v) for v in values])
            ax.minorticks_off()
            ax.set_xlabel("the family's parameter: ε, α, c or Q₁ (log scale)")
        else:
            for label, r in data.results.items():
                steps = np.arange(1, r.average_reward.size + 1)
                y = getattr(r, panel)
                scale = 100.0 if panel == "optimal_action" else 1.0
                ax.plot(steps, scale * y, lw=0.9, label=label)
            ax.set_xlabel("steps")
        if panel == "optimal_action":
            ax.axhline(100.0, color="k", lw=0.8, ls="--", label="always optimal")
            ax.set_ylim(0, 101)
        else:
            ax.axhline(best, color="k", lw=0.8, ls="--", label=f"E[max q*] = {best:.4f} (exact)")
        ax.set_ylabel(_PANEL_LABELS[panel])
        _outside_legend(ax)
    axes[0].set_title(data.title, fontsize=9)
    _save_figure(fig, path)


def bandit_online_figure(result: Comparison, path: Path) -> None:
    """What the SB3 agent earned while learning, beside ε-greedy and UCB on the same tasks,
    with the exact best average reward (mean over the tasks of max q*) as a line."""
    a, m = result.judgement.arrays, result.metrics
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    steps = np.arange(1, a["epsilon_greedy_reward"].size + 1)
    for label, x, reward, optimal in (
        (f"{result.algo} (SB3)", a["pulls"], a["online_reward"], a["online_optimal"]),
        ("ε-greedy ε = 0.1", steps, a["epsilon_greedy_reward"], a["epsilon_greedy_optimal"]),
        ("UCB c = 2", steps, a["ucb_reward"], a["ucb_optimal"]),
    ):
        top.plot(x, reward, lw=0.8, label=label)
        bottom.plot(x, 100 * optimal, lw=0.8, label=label)
    best = m["best_average_reward"]
    top.axhline(best, color="k", lw=0.8, ls="--", label=f"mean max q* = {best:.4f} (exact)")
    bottom.axhline(100.0, color="k", lw=0.8, ls="--")
    top.set_ylabel("average reward")
    bottom.set_ylabel("% optimal action")
    bottom.set_xlabel("pulls")
    _outside_legend(top)
    _outside_legend(bottom)
    top.set_title(
        f"{result.env_id}  {result.algo}  {m['tasks']} tasks  seed {result.seed}", fontsize=9
    )
    _save_figure(fig, path)


def lq_figure(runs: dict[str, LQRun], optimum: LQSolution, path: Path) -> None:
    """Per variant, in one colour on both panels: the exact J*/J(θ_k) of every iterate
    (1: the optimum; 0: a diverged run, J = −∞, marked where it diverged), and the gap
    u(x) − u*(x) of its last control law u(x) = θ1 x + θ2 to the optimal u*(x) of
    ``optimum`` at step 0 (the Riccati solution over the runs' horizon,
    :func:`rl_envs.solvers.lq_solve`); the laws themselves lie on top of each other."""
    horizon = optimum.horizon
    first = next(iter(runs.values()))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 7))
    x = np.linspace(-6, 6, 121)
    u_star = optimum.action(x, 0)
    diverged = []
    for i, (label, run) in enumerate(runs.items()):
        color = colors[i % len(colors)]
        k = np.arange(run.J.size)
        ratio = np.where(np.isfinite(run.J), run.J_star / np.where(run.J < 0, run.J, -np.inf), 0.0)
        theta = run.thetas[-1]
        finite = np.isfinite(run.J[-1]) and np.isfinite(theta).all()
        gone = run.diverged_at if run.diverged_at is not None else (None if finite else k[-1])
        note = f"  (diverged at update {gone})" if gone is not None else ""
        if gone is None:
            top.plot(k, ratio, lw=1.2, color=color, label=label)
        else:  # drawn wider the earlier it comes, so that runs diverged alike all show
            width = max(5.0 - 1.6 * len(diverged), 1.0)
            top.plot(k, ratio, lw=width, ls="--", alpha=0.8, color=color, label=label + note)
            top.plot([gone], [0.0], "X", color=color, ms=9, gid=f"diverged:{label}")
            diverged.append((label, gone, color))
        if finite:
            bottom.plot(x, theta[0] * x + theta[1] - u_star, lw=1.2, color=color,
                        label=f"{label}: θ = ({theta[0]:.3f}, {theta[1]:.3f})")  # fmt: skip
    top.axhline(1.0, color="k", lw=0.8, ls="--", label=f"optimum J* = {first.J_star:.3f} (Riccati)")
    top.axhline(0.99, color="grey", lw=0.6, ls=":", label="within 1% (J*/J = 0.99)")
    top.set_ylim(-0.05, 1.08)
    top.set_xlabel("update")
    top.set_ylabel("J*/J(θ) (exact; 0: diverged)")
    _outside_legend(top)
    bottom.axhline(0.0, color="k", lw=0.8, ls="--", label="u*(x), step 0 (Riccati): gap 0")
    for i, (label, gone, color) in enumerate(diverged):
        top.text(0.35, 0.35 - 0.08 * i, f"{label}: diverged at update {gone} (J = −∞)",
                 transform=top.transAxes, color=color, fontsize=8, va="top")  # fmt: skip
        bottom.text(0.02, 0.95 - 0.08 * i, f"{label}: diverged at update {gone}, no law",
                    transform=bottom.transAxes, color=color, fontsize=8, va="top")  # fmt: skip
    bottom.set_xlabel("x")
    bottom.set_ylabel("u(x) − u*(x)")
    _outside_legend(bottom)
    top.set_title(f"{first.method} on deck 001's LQ system, T = {horizon}", fontsize=9)
    _save_figure(fig, path)


def control_figure(result: Comparison, path: Path) -> None:
    """The learned control law u(x) against the optimal u*(x) (Riccati, step 0), and their
    gap u(x) − u*(x) (near the optimum the two laws lie on top of each other)."""
    a, m = result.judgement.arrays, result.metrics
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    learned = f"{result.algo} mean action (θ ≈ {m['theta1']:.3f}, {m['theta2']:.3f})"
    top.plot(a["x"], a["u_star"], color="k", lw=2, alpha=0.4, label="u*(x), step 0 (Riccati)")
    top.plot(a["x"], a["u"], lw=1, color="C0", label=learned)
    top.set_ylabel("u(x)")
    _outside_legend(top)
    bottom.axhline(0.0, color="k", lw=0.8, ls="--", label="u*(x): gap 0")
    bottom.plot(a["x"], np.asarray(a["u"]) - np.asarray(a["u_star"]), lw=1, color="C0",
                label=f"{result.algo}: u(x) − u*(x)")  # fmt: skip
    bottom.set_xlabel("x")
    bottom.set_ylabel("u(x) − u*(x)")
    _outside_legend(bottom)
    top.set_title(f"{run_title(result)}  J*/J = {m['normalized_score']:.4f}", fontsize=9)
    _save_figure(fig, path)


def error_curves_figure(data: ErrorCurves, path: Path) -> None:
    """Géron's Figure 18-9 as exact errors: Q-value iteration against sweeps (left), the
    model-free learners against environment steps (right); the exact q* is the zero line."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    left.plot(data.sweeps.x, data.sweeps.error, marker=".", label=data.sweeps.label)
    left.set_xlabel("sweeps over the model")
    for curve in data.learners:
        right.plot(curve.x, curve.error, label=curve.label)
    right.set_xlabel("environment steps")
    for ax in (left, right):
        ax.axhline(0.0, color="k", lw=0.8, ls="--", label="exact q* (value iteration)")
        ax.set_ylabel("max |Q̂ − q*|")
        ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
        _legend_below(ax)
    title = env_title(data.env_id, data.env_kwargs)
    fig.suptitle(f"{title}  γ = {data.gamma}  (after Géron, Figure 18-9)", fontsize=9)
    _save_figure(fig, path)


# ---------------------------------------------------------------------------- sweeps
def _label(algo: str, variant: str) -> str:
    return algo if variant == "default" else f"{algo} ({variant})"


#: Sweep figures are read on a slide: larger type than matplotlib's default.
_SLIDE = {"font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11, "legend.fontsize": 10,
          "xtick.labelsize": 10, "ytick.labelsize": 10, "lines.linewidth": 2.0}  # fmt: skip


def _group_colours(groups: list[tuple[str, str]]) -> dict[tuple[str, str], str]:
    """One colour per ``(algo, variant)``, in the order given (the summary's), the same in
    every panel and in both of a report's figures."""
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colours = [*cycle, *plt.get_cmap("tab20").colors[1::2]]
    return {g: colours[i % len(colours)] for i, g in enumerate(dict.fromkeys(groups))}


def _group_width(colours: dict[tuple[str, str], str], group: tuple[str, str]) -> float:
    """Earlier groups drawn wider, so that a group whose curve equals a later one's still
    shows around it."""
    return max(4.0 - 1.0 * list(colours).index(group), 1.2)


def _env_axes(n: int, rows: int = 1) -> tuple[plt.Figure, np.ndarray]:
    fig, axes = plt.subplots(rows, n, figsize=(5.2 * n, 4.2 * rows), squeeze=False)
    return fig, axes


def _runs_note(counts: list[int]) -> str:
    """How many runs each group of a panel has: ``n = 4 runs each`` or ``n = 3–5 runs``."""
    if not counts:
        return ""
    low, high = min(counts), max(counts)
    return f"n = {low} runs each" if low == high else f"n = {low}–{high} runs per group"


def _group_legend(fig: plt.Figure, colours: dict[tuple[str, str], str], shown: set) -> None:
    """One legend for the whole figure, right of every panel: a line per group drawn, then
    the reference lines."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, lw=2.5, label=_label(*g))
               for g, c in colours.items() if g in shown]  # fmt: skip
    handles += [
        Line2D([], [], color="k", lw=0.8, ls="--", label="exact optimum"),
        Line2D([], [], color="grey", lw=0.8, ls=":", label="uniform random (score 0)"),
    ]
    fig.legend(handles=handles, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False)


def score_distributions_figure(
    distributions: list[ScoreDistribution],
    path: Path,
    groups: list[tuple[str, str]] | None = None,
) -> None:
    """Per env, each group's run-score distribution
    (:func:`~baselines.report.score_distributions`): the fraction of its runs whose exact
    normalised score is at least τ, with its 95% bootstrap band; the exact optimum (τ = 1)
    and uniform random (τ = 0) marked. ``groups`` (``(algo, variant)`` in the summary's
    order) fixes each group's colour, the same as in :func:`sweep_curves_figure`; one legend
    for all panels, outside them."""
    if groups is None:
        groups = [g for d in distributions for g in d.curves]
    colours = _group_colours(groups)
    shown: set = set()
    with plt.rc_context(_SLIDE):
        fig, axes = _env_axes(len(distributions))
        for ax, dist in zip(axes[0], distributions, strict=True):
            counts = [n for (_, _, _, n) in dist.curves.values()]
            ax.set_title(f"{dist.env_id}\n{_runs_note(counts)}")
            if not dist.curves:
                ax.text(0.5, 0.5, "no policy learned (prediction)", ha="center",
                        transform=ax.transAxes)  # fmt: skip
                continue
            for key, (point, low, high, _n) in dist.curves.items():
                colour = colours[key]
                ax.plot(dist.taus, point, color=colour, lw=_group_width(colours, key),
                        label=_label(*key))  # fmt: skip
                ax.fill_between(dist.taus, low, high, color=colour, alpha=0.15, lw=0)
                shown.add(key)
            ax.axvline(1.0, color="k", lw=0.8, ls="--")
            ax.axvline(0.0, color="grey", lw=0.8, ls=":")
            ax.set_xlabel("normalised score τ (exact)")
            ax.set_ylabel("fraction of runs with score ≥ τ")
            ax.set_ylim(-0.02, 1.02)
        _group_legend(fig, colours, shown)
        _save_figure(fig, path)


def sweep_curves_figure(
    curves: list, path: Path, groups: list[tuple[str, str]] | None = None
) -> None:
    """Per env (columns): the IQM across seeds of the exact normalised score (top) and of
    the value error (bottom) against environment steps, with 95% bootstrap bands; the exact
    optimum (score 1, error 0) as a dashed line. ``groups`` fixes the colours as in
    :func:`score_distributions_figure`; one legend for all panels, outside them."""
    envs = list(dict.fromkeys(c.env_id for c in curves))
    colours = _group_colours(
        groups if groups is not None else [(c.algo, c.variant) for c in curves]
    )
    shown: set = set()
    with plt.rc_context(_SLIDE):
        fig, axes = _env_axes(len(envs), rows=2)
        for column, env_id in enumerate(envs):
            top, bottom = axes[0, column], axes[1, column]
            counts = []
            for c in (c for c in curves if c.env_id == env_id):
                counts.append(next(iter(c.runs.values())).shape[0] if c.runs else 0)
                colour = colours[(c.algo, c.variant)]
                for ax, name in ((top, "score"), (bottom, "value_error")):
                    if name not in c.bands:
                        continue
                    point, low, high = c.bands[name]
                    if name == "value_error":  # log scale: an exact zero sits at the floor
                        point, low, high = (np.maximum(v, 1e-12) for v in (point, low, high))
                    width = _group_width(colours, (c.algo, c.variant))
                    ax.plot(c.steps, point, color=colour, lw=width, label=_label(c.algo, c.variant))
                    ax.fill_between(c.steps, low, high, color=colour, alpha=0.15, lw=0)
                    shown.add((c.algo, c.variant))
            top.axhline(1.0, color="k", lw=0.8, ls="--")
            top.set_ylabel("normalised score, IQM")
            top.set_title(f"{env_id}\n{_runs_note(counts)}")
            if bottom.lines:
                bottom.set_yscale("log")
            bottom.set_ylabel("max |V̂ − V|, IQM\n(V*: control, v_π: prediction)")
            bottom.set_xlabel("environment steps")
        _group_legend(fig, colours, shown)
        _save_figure(fig, path)
