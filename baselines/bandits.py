"""The chapter-2 bandit methods on the 10-armed testbed, vectorised across runs.

    from baselines.bandits import run_testbed
    result = run_testbed("epsilon-greedy", runs=2000, steps=1000, seed=0, epsilon=0.1)
    result.average_reward, result.optimal_action      # each (steps,), with standard errors
    result.window_average_reward                       # last 100 steps: (mean, standard error)

Every method advances all runs one step at a time with array operations (no loop over
runs). Standard errors are std over runs / √runs, of one step's values or of each run's mean
over a window of steps: the runs are independent, the steps of one run are not.

Randomness comes from two streams spawned from ``seed``: the *task* stream draws each run's
q* and the reward noise z of every (run, step) — a pull of arm a pays q*(a) + reward_std·z —
and the *agent* stream draws the methods' own random choices. So all methods run with the
same seed meet the same tasks and the same noise (common random numbers) and their curves
differ only by what they do.

The gradient bandit's baseline follows the corrected printing of Sutton & Barto (2018,
section 2.8): R̄_t is the average of the rewards *before* t (with R̄_1 ≐ R_1). The first
printing's "up through and including time t" is ``baseline="inclusive"``; see ``run_testbed``.

Sutton & Barto (2018), sections 2.2–2.8; decks 000 and 003.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_bool, check_int, check_real, check_seed, check_size
from rl_envs.envs.base import check_range

#: Methods ``run_testbed`` knows, and their parameters (defaults in ``_METHOD_DEFAULTS``).
METHODS = ("epsilon-greedy", "ucb", "softmax", "gradient")
#: The gradient bandit's ``baseline`` values (``True`` means "exclusive", ``False`` "none").
BASELINES = ("exclusive", "inclusive", "none")
_METHOD_DEFAULTS: dict[str, dict[str, Any]] = {
    "epsilon-greedy": {"epsilon": 0.1, "alpha": None, "initial": 0.0},
    "ucb": {"c": 2.0, "alpha": None, "initial": 0.0},
    "softmax": {"tau": 1.0, "alpha": None, "initial": 0.0},
    "gradient": {"alpha": 0.1, "baseline": "exclusive"},
}
_ENV_DEFAULTS: dict[str, Any] = {
    "k": 10,
    "q_mean": 0.0,
    "q_std": 1.0,
    "reward_std": 1.0,
    "walk_std": 0.0,
}


def softmax(Q: ArrayLike, tau: float, axis: int = -1) -> NDArray[np.float64]:
    """Gibbs/Boltzmann action probabilities ``exp(Q/τ) / Σ exp(Q/τ)`` along ``axis``.

    Deck 003's table: Q = (1, 2, -3) gives (0.0180, 0.9820, < 0.0001) at τ = 0.25 and
    (0.3366, 0.3400, 0.3234) at τ = 100.
    """
    tau = check_real("tau", tau, low=0.0, low_open=True)
    z = np.asarray(Q, dtype=np.float64) / tau
    z = np.exp(z - z.max(axis=axis, keepdims=True))  # shifted: no overflow at small τ
    return z / z.sum(axis=axis, keepdims=True)


def expected_max_reward(k: int = 10, q_mean: float = 0.0, q_std: float = 1.0) -> float:
    """E[max_a q*(a)] for k i.i.d. N(q_mean, q_std²) arms: the best average reward any
    method can reach on the stationary testbed, by numerical integration (not sampling):
    q_mean + q_std ∫ x · k φ(x) Φ(x)^(k-1) dx.  For k = 10: 1.5388."""
    from scipy import integrate, stats

    k = check_int("k", k, low=1)
    q_mean, q_std = check_real("q_mean", q_mean), check_real("q_std", q_std, low=0.0)

    def x_times_density_of_max(x: float) -> float:
        return x * k * stats.norm.pdf(x) * stats.norm.cdf(x) ** (k - 1)

    value, _ = integrate.quad(x_times_density_of_max, -np.inf, np.inf, epsabs=1e-13, epsrel=1e-13)
    return float(q_mean + q_std * value)


def mean_and_se(per_run: ArrayLike) -> tuple[float, float]:
    """The mean of one number per independent run, and its standard error
    std(ddof=1) / √runs (0 for a single run)."""
    x = np.asarray(per_run, dtype=np.float64).reshape(-1)
    se = float(x.std(ddof=1) / np.sqrt(x.size)) if x.size > 1 else 0.0
    return float(x.mean()), se


@dataclass(frozen=True)
class TestbedResult:
    """Per-step averages over runs with their standard errors (std over runs / √runs), and
    per-run summaries from which any statistic over steps gets an honest standard error.

    Per-step arrays are (steps,); per-run arrays are (runs,). ``window`` is how many final
    steps ``run_window_*`` average over. ``actions`` and ``rewards`` (steps, runs) are kept
    only with ``run_testbed(..., record_pulls=True)``.
    """

    __test__ = False  # not a pytest class

    method: str
    params: dict[str, Any]
    runs: int
    average_reward: NDArray[np.float64]
    average_reward_se: NDArray[np.float64]
    optimal_action: NDArray[np.float64]
    optimal_action_se: NDArray[np.float64]
    run_average_reward: NDArray[np.float64]  # (runs,): each run's reward averaged over steps
    q_star: NDArray[np.float64]  # (runs, k): each run's true arm values at step 1
    window: int
    run_window_reward: NDArray[np.float64]  # (runs,): reward averaged over the last window
    run_window_optimal: NDArray[np.float64]  # (runs,): fraction optimal in the last window
    actions: NDArray[np.intp] | None = None  # (steps, runs) with record_pulls
    rewards: NDArray[np.float64] | None = None  # (steps, runs) with record_pulls

    @property
    def overall_average_reward(self) -> tuple[float, float]:
        """The reward averaged over all steps and runs (Figure 2.6's y), and its standard
        error from the per-run averages (runs are independent; steps within a run are not)."""
        return mean_and_se(self.run_average_reward)

    @property
    def window_average_reward(self) -> tuple[float, float]:
        """The reward averaged over the last ``window`` steps and all runs, and its standard
        error from the per-run window averages."""
        return mean_and_se(self.run_window_reward)

    @property
    def window_optimal_action(self) -> tuple[float, float]:
        """The fraction of optimal actions over the last ``window`` steps and all runs, and
        its standard error from the per-run window fractions."""
        return mean_and_se(self.run_window_optimal)


def _params(method: str, kwargs: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    if method not in METHODS:
        raise ValueError(f"method must be one of {list(METHODS)}, got {method!r}")
    known = set(_METHOD_DEFAULTS[method]) | set(_ENV_DEFAULTS)
    unknown = sorted(set(kwargs) - known)
    if unknown:
        raise TypeError(f"{method}: unknown parameter(s) {unknown}; known: {sorted(known)}")
    p = {**_METHOD_DEFAULTS[method], **{k: v for k, v in kwargs.items() if k not in _ENV_DEFAULTS}}
    env = {**_ENV_DEFAULTS, **{k: v for k, v in kwargs.items() if k in _ENV_DEFAULTS}}
    env["k"] = check_int("k", env["k"], low=2)
    env["q_mean"] = check_real("q_mean", env["q_mean"])
    for name in ("q_std", "reward_std", "walk_std"):
        env[name] = check_real(name, env[name], low=0.0)
    if "epsilon" in p:
        p["epsilon"] = check_range("epsilon", p["epsilon"], 0.0, 1.0)
    if "c" in p:
        p["c"] = check_range("c", p["c"], 0.0, np.inf)
    if "tau" in p:
        p["tau"] = check_real("tau", p["tau"], low=0.0, low_open=True)
    if "initial" in p:
        p["initial"] = check_real("initial", p["initial"])
    if p.get("alpha") is not None:
        p["alpha"] = check_range("alpha", p["alpha"], 0.0, 1.0, open_low=True)
    if "baseline" in p:
        b = p["baseline"]
        if isinstance(b, bool | np.bool_):
            b = "exclusive" if b else "none"
        if not isinstance(b, str) or b not in BASELINES:
            raise ValueError(
                f"baseline must be one of {list(BASELINES)} (or True = 'exclusive', "
                f"False = 'none'), got {p['baseline']!r}"
            )
        p["baseline"] = b
    return p, env


def argmax_random_ties(values: NDArray, u: NDArray) -> NDArray[np.intp]:
    """Column-wise argmax of ``values`` (k, n) with ties broken uniformly at random.

    ``u`` holds one uniform [0, 1) number per column; among the m maximal entries of a
    column the ⌊u·m⌋-th (counting from 0, top to bottom) wins. Only column reductions,
    which are the fast ones on a (k, n) array, and the tie-ranking only where m > 1.
    """
    ties = values == values.max(axis=0)
    count = ties.sum(axis=0)
    a = (np.arange(values.shape[0], dtype=np.float64) @ ties).astype(np.intp)  # m = 1
    tied = np.flatnonzero(count > 1)
    if tied.size:
        rank = ties[:, tied].cumsum(axis=0)  # rank[i] = how many maxima are at rows <= i
        j = (u[tied] * count[tied]).astype(np.intp)
        a[tied] = (rank <= j).sum(axis=0)
    return a


def sample_columns(probs: NDArray, u: NDArray) -> NDArray[np.intp]:
    """One index per column of ``probs`` (k, n), by inverse-CDF sampling with ``u``."""
    idx = (probs.cumsum(axis=0) <= u).sum(axis=0)
    return np.minimum(idx, probs.shape[0] - 1)  # guards float rounding of the total at 1


class _ActionValues:
    """Q estimates for greedy, ε-greedy, UCB and softmax selection (section 2.4, 2.5)."""

    def __init__(self, k: int, runs: int, p: dict[str, Any]) -> None:
        self.p = p
        self.Q = np.full((k, runs), float(p.get("initial", 0.0)))
        self.N = np.zeros((k, runs))

    def act(self, t: int, rng: np.random.Generator) -> NDArray[np.intp]:
        p, (k, runs) = self.p, self.Q.shape
        if "epsilon" in p:
            explore = rng.random(runs) < p["epsilon"]
            a = argmax_random_ties(self.Q, rng.random(runs))
            return np.where(explore, rng.integers(0, k, runs), a)
        if "c" in p:
            with np.errstate(divide="ignore", invalid="ignore"):  # N = 0: untried first
                upper = self.Q + p["c"] * np.sqrt(np.log(t) / self.N)
            return argmax_random_ties(np.where(self.N == 0, np.inf, upper), rng.random(runs))
        return sample_columns(softmax(self.Q, p["tau"], axis=0), rng.random(runs))

    def learn(self, flat: NDArray[np.intp], a: NDArray[np.intp], R: NDArray, t: int) -> None:
        N, Q = self.N.reshape(-1), self.Q.reshape(-1)
        n = N[flat] + 1
        N[flat] = n
        q = Q[flat]
        Q[flat] = q + (R - q) / n if self.p["alpha"] is None else q + self.p["alpha"] * (R - q)


class _GradientBandit:
    """Preferences H, π = softmax(H), H ← H + α (R_t − R̄_t)(1[a] − π) (section 2.8).

    ``baseline``: "exclusive" R̄_t = mean(R_1 … R_{t−1}), R̄_1 = R_1 (the book);
    "inclusive" R̄_t = mean(R_1 … R_t); "none" R̄_t = 0.
    """

    def __init__(self, k: int, runs: int, p: dict[str, Any]) -> None:
        self.p = p
        self.H = np.zeros((k, runs))
        self.mean_reward = np.zeros(runs)
        self.pi = np.full((k, runs), 1.0 / k)

    def act(self, t: int, rng: np.random.Generator) -> NDArray[np.intp]:
        self.pi = softmax(self.H, 1.0, axis=0)
        return sample_columns(self.pi, rng.random(self.H.shape[1]))

    def learn(self, flat: NDArray[np.intp], a: NDArray[np.intp], R: NDArray, t: int) -> None:
        before = self.mean_reward if t > 1 else R  # the book's R̄_t; R̄_1 ≐ R_1
        self.mean_reward = self.mean_reward + (R - self.mean_reward) / t  # now includes R_t
        baseline = {"exclusive": before, "inclusive": self.mean_reward, "none": 0.0}
        step = self.p["alpha"] * (R - baseline[self.p["baseline"]])
        self.H -= step * self.pi
        self.H.reshape(-1)[flat] += step


#: :func:`run_testbed` refuses, before allocating, a testbed estimated (by
#: :func:`testbed_bytes`) above this many bytes: 4 GiB, about 4·10^8 run-steps (the book's
#: 2,000 x 1,000 needs 19 MB). Pass ``max_bytes=`` to go past it.
MAX_TESTBED_BYTES = 4 * 2**30


def testbed_bytes(runs: int, steps: int, k: int, *, record_pulls: bool = False) -> int:
    """An upper estimate of :func:`run_testbed`'s peak memory: the (steps, runs) rewards
    and optimal flags (and pulls), and about eight (k, runs) tables (values, counts, the
    tasks' q*, and one step's temporaries)."""
    return steps * runs * (9 + 8 * record_pulls) + 64 * k * runs + 128 * runs


def run_testbed(
    method: str,
    runs: int = 2000,
    steps: int = 1000,
    seed: int = 0,
    *,
    q_star: ArrayLike | None = None,
    window: int | None = None,
    record_pulls: bool = False,
    max_bytes: int | None = MAX_TESTBED_BYTES,
    **kwargs: Any,
) -> TestbedResult:
    """Run ``method`` on ``runs`` independent bandit tasks for ``steps`` pulls each.

    Methods and parameters (Sutton & Barto section):

    * ``"epsilon-greedy"`` (2.2–2.6): ``epsilon``; ``alpha=None`` for sample averages
      Q ← Q + (R − Q)/N, or a constant step size; ``initial`` Q₁ (optimistic > 0). ε = 0 is
      the greedy method. Greedy ties are broken at random.
    * ``"ucb"`` (2.7): argmax Q + c √(ln t / N), untried arms first; ``c``, ``alpha``,
      ``initial``.
    * ``"softmax"`` (deck 003): Gibbs selection with temperature ``tau``; ``alpha``,
      ``initial``.
    * ``"gradient"`` (2.8): preferences H, π = softmax(H), H_{t+1} = H_t + α (R_t − R̄_t)
      (1[A_t] − π_t); ``alpha``; ``baseline`` one of :data:`BASELINES`:

      - ``"exclusive"`` (default, ``True``): the book's corrected printing, "R̄_t ∈ ℝ is the
        average of the rewards up to but not including time t (with R̄_1 ≐ R_1)". Such a
        baseline does not depend on A_t, as section 2.8's derivation requires.
      - ``"inclusive"``: the first printing's "the average of all the rewards up through and
        including time t", which depends on A_t through R_t. Since R_t − mean(R_1 … R_t) =
        (1 − 1/t)(R_t − mean(R_1 … R_{t−1})), this is the book's update with the step size
        α(1 − 1/t): half of it at t = 2, within 1% of it after t = 100. The smaller early
        steps still show at the end: Figure 2.5's α = 0.4 ends 2.7 ± 0.9 points higher in %
        optimal action than with the book's baseline (2000 runs, seed 0).
      - ``"none"`` (``False``): R̄_t = 0.

      The decks do not cover the gradient bandit (deck 000 lists "gradient based ascent
      using SoftMax" as not covered); the default follows the textbook's corrected text.

    Env keywords as in ``RLBasics/KArmedBandit-v0``: ``k``, ``q_mean`` (Figure 2.5 uses
    +4), ``q_std``, ``reward_std``, ``walk_std`` (non-stationary, Exercise 2.5).
    ``q_star`` (runs, k) fixes the tasks' true values instead of drawing them.

    ``window`` (default: the last 10% of steps, at least 1) is how many final steps each
    run's ``run_window_reward`` and ``run_window_optimal`` average over, so that a late-steps
    average gets its standard error from the independent runs. ``record_pulls=True`` also
    returns every pull's arm and reward, (steps, runs) each; by default the result holds only
    (steps,) and (runs,) arrays and the (runs, k) ``q_star``. A testbed estimated above
    ``max_bytes`` (default :data:`MAX_TESTBED_BYTES`; None: no bound) is refused before
    anything is allocated.

    Per step the agent stream gives, in this order: ε-greedy ``random(runs)`` (explore?),
    ``random(runs)`` (tie-break), ``integers(0, k, runs)`` (exploring arm); UCB
    ``random(runs)`` (tie-break); softmax and gradient ``random(runs)`` (sample). The task
    stream gives ``standard_normal(runs)`` (reward noise), then, if ``walk_std`` > 0,
    ``standard_normal((k, runs))`` (the walk).
    """
    p, env = _params(method, kwargs)
    runs, steps = check_int("runs", runs, low=1), check_int("steps", steps, low=1)
    seed, k = check_seed("seed", seed), env["k"]
    record_pulls = check_bool("record_pulls", record_pulls)
    check_size(
        f"a testbed of {runs:,} runs x {steps:,} steps x {k} arms",
        testbed_bytes(runs, steps, k, record_pulls=record_pulls),
        max_bytes,
        way_past="use fewer runs or steps (the book: 2,000 x 1,000), or pass run_testbed "
        "a larger max_bytes= (None: no bound)",
    )
    window = _window(window, steps)
    task_seq, agent_seq = np.random.SeedSequence(seed).spawn(2)
    task, rng = np.random.default_rng(task_seq), np.random.default_rng(agent_seq)
    q = _tasks(q_star, env, task, runs)  # (k, runs): column reductions are the fast ones
    agent = _GradientBandit(k, runs, p) if method == "gradient" else _ActionValues(k, runs, p)
    q_first = q.T.copy()
    rewards, optimal, actions = _play(agent, q, env, task, rng, steps, record_pulls)
    se = np.sqrt(runs)
    return TestbedResult(
        method=method,
        params={**p, **env},
        runs=runs,
        average_reward=rewards.mean(axis=1),
        average_reward_se=rewards.std(axis=1, ddof=1) / se if runs > 1 else np.zeros(steps),
        optimal_action=optimal.mean(axis=1),
        optimal_action_se=optimal.std(axis=1, ddof=1) / se if runs > 1 else np.zeros(steps),
        run_average_reward=rewards.mean(axis=0),
        q_star=q_first,
        window=window,
        run_window_reward=rewards[-window:].mean(axis=0),
        run_window_optimal=optimal[-window:].mean(axis=0),
        actions=actions,
        rewards=rewards if record_pulls else None,
    )


def _window(window: Any, steps: int) -> int:
    """How many final steps the per-run averages cover (default: the last 10%)."""
    if window is None:
        return max(1, steps // 10)
    integer = isinstance(window, int | np.integer) and not isinstance(window, bool)
    if not integer or not 1 <= window <= steps:
        raise ValueError(f"window must be an integer in [1, steps] = [1, {steps}], got {window!r}")
    return int(window)


def _tasks(
    q_star: ArrayLike | None, env: dict[str, Any], task: np.random.Generator, runs: int
) -> NDArray[np.float64]:
    """The tasks' true values, (k, runs): drawn from the task stream, or the given ones."""
    k = env["k"]
    if q_star is None:
        return env["q_mean"] + env["q_std"] * task.standard_normal((k, runs))
    q = np.array(q_star, dtype=np.float64).T.copy()
    if q.shape != (k, runs) or not np.isfinite(q).all():
        raise ValueError(f"q_star must be a finite (runs, k) = ({runs}, {k}) array")
    return q


def _play(
    agent: Any,
    q: NDArray[np.float64],
    env: dict[str, Any],
    task: np.random.Generator,
    rng: np.random.Generator,
    steps: int,
    record_pulls: bool,
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.intp] | None]:
    """Every run's ``steps`` pulls in lockstep: rewards and optimal-arm flags (steps, runs),
    and the arms pulled if ``record_pulls``. ``q`` drifts in place when ``walk_std`` > 0."""
    runs = q.shape[1]
    columns = np.arange(runs)
    best = q.max(axis=0)
    rewards = np.empty((steps, runs))
    optimal = np.empty((steps, runs), dtype=bool)
    actions = np.empty((steps, runs), dtype=np.intp) if record_pulls else None
    for t in range(1, steps + 1):
        a = agent.act(t, rng)
        if actions is not None:
            actions[t - 1] = a
        flat = a * runs + columns
        q_a = q.reshape(-1)[flat]
        R = q_a + env["reward_std"] * task.standard_normal(runs)
        agent.learn(flat, a, R, t)
        rewards[t - 1] = R
        optimal[t - 1] = q_a == best
        if env["walk_std"] > 0:
            q += env["walk_std"] * task.standard_normal(q.shape)
            best = q.max(axis=0)
    return rewards, optimal, actions


# ---------------------------------------------------------------------------- figures
@dataclass(frozen=True)
class Method:
    """One line of a figure: a method with its parameters (``run_testbed`` keywords)."""

    label: str
    method: str
    params: dict[str, Any]


@dataclass(frozen=True)
class FigureSpec:
    """A figure of Sutton & Barto chapter 2: its curves (2.2–2.5) or its parameter study
    (2.6: per family, a ``run_testbed`` keyword swept over powers of 2)."""

    number: str
    title: str
    curves: tuple[Method, ...] = ()
    panels: tuple[str, ...] = ("average_reward", "optimal_action")
    env: dict[str, Any] = field(default_factory=dict)
    # family label -> (method, fixed params, swept keyword, exponents of 2)
    sweeps: dict[str, tuple[str, dict[str, Any], str, tuple[int, ...]]] = field(
        default_factory=dict
    )


FIGURES: dict[str, FigureSpec] = {
    "2.2": FigureSpec(
        "2.2",
        "ε-greedy action-value methods with sample averages",
        (
            Method("ε = 0 (greedy)", "epsilon-greedy", {"epsilon": 0.0}),
            Method("ε = 0.01", "epsilon-greedy", {"epsilon": 0.01}),
            Method("ε = 0.1", "epsilon-greedy", {"epsilon": 0.1}),
        ),
    ),
    "2.3": FigureSpec(
        "2.3",
        "optimistic initial values (α = 0.1)",
        (
            Method(
                "optimistic, greedy: Q₁ = 5, ε = 0",
                "epsilon-greedy",
                {"epsilon": 0.0, "initial": 5.0, "alpha": 0.1},
            ),
            Method(
                "realistic, ε-greedy: Q₁ = 0, ε = 0.1",
                "epsilon-greedy",
                {"epsilon": 0.1, "initial": 0.0, "alpha": 0.1},
            ),
        ),
    ),
    "2.4": FigureSpec(
        "2.4",
        "upper-confidence-bound action selection",
        (
            Method("UCB c = 2", "ucb", {"c": 2.0}),
            Method("ε-greedy ε = 0.1", "epsilon-greedy", {"epsilon": 0.1}),
        ),
    ),
    "2.5": FigureSpec(
        "2.5",
        "gradient bandit, q*(a) drawn around +4",
        (
            Method("α = 0.1, with baseline", "gradient", {"alpha": 0.1, "baseline": "exclusive"}),
            Method("α = 0.4, with baseline", "gradient", {"alpha": 0.4, "baseline": "exclusive"}),
            Method("α = 0.1, without baseline", "gradient", {"alpha": 0.1, "baseline": "none"}),
            Method("α = 0.4, without baseline", "gradient", {"alpha": 0.4, "baseline": "none"}),
        ),
        env={"q_mean": 4.0},
    ),
    "2.6": FigureSpec(
        "2.6",
        "parameter study: average reward over the first {steps} steps",
        panels=("overall_average_reward",),
        sweeps={
            "ε-greedy (ε)": ("epsilon-greedy", {}, "epsilon", tuple(range(-7, -1))),
            "gradient bandit (α)": (
                "gradient",
                {"baseline": "exclusive"},
                "alpha",
                tuple(range(-5, 1)),
            ),
            "UCB (c)": ("ucb", {}, "c", tuple(range(-4, 3))),
            "greedy, optimistic, α = 0.1 (Q₁)": (
                "epsilon-greedy",
                {"epsilon": 0.0, "alpha": 0.1},
                "initial",
                tuple(range(-2, 3)),
            ),
        },
    ),
}


@dataclass(frozen=True)
class FigureData:
    """What a figure shows: one ``TestbedResult`` per curve (per swept value for 2.6), and
    the exact best average reward E[max_a q*(a)] of its tasks."""

    spec: FigureSpec
    results: dict[str, TestbedResult]  # 2.2-2.5: by curve label
    sweeps: dict[str, list[tuple[float, TestbedResult]]]  # 2.6: family -> (value, result)
    best_average_reward: float
    steps: int = 1000  # per run

    @property
    def title(self) -> str:
        """``Sutton & Barto Figure N: ...``, with the number of steps actually run."""
        return f"Sutton & Barto Figure {self.spec.number}: " + self.spec.title.format(
            steps=self.steps
        )


def reproduce_figure(
    number: str,
    runs: int = 2000,
    steps: int = 1000,
    seed: int = 0,
    progress: Any = None,
) -> FigureData:
    """Run every curve of Sutton & Barto's Figure ``number`` ("2.2" … "2.6") on the same
    tasks (common random numbers). ``progress(n_total)`` may return a callable advanced
    once per testbed (e.g. a tqdm bar's ``update``)."""
    if number not in FIGURES:
        raise ValueError(f"figure must be one of {list(FIGURES)}, got {number!r}")
    runs, steps = check_int("runs", runs, low=1), check_int("steps", steps, low=1)
    seed = check_seed("seed", seed)  # before any testbed runs
    spec = FIGURES[number]
    check_size(
        f"Figure {number}'s testbeds of {runs:,} runs x {steps:,} steps",
        testbed_bytes(runs, steps, int(spec.env.get("k", 10))),
        MAX_TESTBED_BYTES,
        way_past="use fewer --runs or --steps (the book: 2,000 x 1,000)",
    )
    jobs: list[tuple[str, float | None, str, dict[str, Any]]] = [
        (c.label, None, c.method, c.params) for c in spec.curves
    ]
    for family, (method, fixed, key, exponents) in spec.sweeps.items():
        jobs += [(family, 2.0**e, method, {**fixed, key: 2.0**e}) for e in exponents]
    tick = progress(len(jobs)) if progress is not None else None
    results: dict[str, TestbedResult] = {}
    sweeps: dict[str, list[tuple[float, TestbedResult]]] = {}
    for label, value, method, params in jobs:
        r = run_testbed(method, runs=runs, steps=steps, seed=seed, **params, **spec.env)
        if value is None:
            results[label] = r
        else:
            sweeps.setdefault(label, []).append((value, r))
        if tick is not None:
            tick(1)
    env = {**_ENV_DEFAULTS, **spec.env}
    best = expected_max_reward(env["k"], env["q_mean"], env["q_std"])
    return FigureData(spec, results, sweeps, best, steps)


def figure_table(data: FigureData) -> str:
    """The numbers behind a figure, as text: per curve the average reward and % optimal
    action over each result's ``window`` (the last 10% of steps by default), ± one standard
    error from the runs' window means; for 2.6 the overall average reward at every swept
    value, ± one standard error from the runs' means."""
    lines = [
        data.title,
        f"best possible average reward E[max_a q*(a)] = {data.best_average_reward:.4f} (exact)",
    ]
    for label, r in data.results.items():
        (reward, reward_se), (best, best_se) = r.window_average_reward, r.window_optimal_action
        lines.append(
            f"  {label:40s} last {r.window} steps: reward {reward:.3f} ± {reward_se:.3f}"
            f"   optimal {100 * best:5.1f}% ± {100 * best_se:.1f}"
        )
    for family, points in data.sweeps.items():
        lines.append(f"  {family}")
        for value, r in points:
            mean, se = r.overall_average_reward
            lines.append(f"    {value:>9.5g}   {mean:.3f} ± {se:.3f}")
    return "\n".join(lines)
