"""The chapter-2 bandit methods on the 10-armed testbed, vectorised across runs.

    from baselines.bandits import run_testbed
    result = run_testbed("epsilon-greedy", runs=2000, steps=1000, seed=0, epsilon=0.1)
    result.average_reward, result.optimal_action      # each (steps,), with standard errors

Every method advances all runs one step at a time with array operations (no loop over
runs). Randomness comes from two streams spawned from ``seed``: the *task* stream draws
each run's q* and the reward noise z of every (run, step) — a pull of arm a pays
q*(a) + reward_std·z — and the *agent* stream draws the methods' own random choices. So all
methods run with the same seed meet the same tasks and the same noise (common random
numbers) and their curves differ only by what they do.

Sutton & Barto (2018), sections 2.2–2.8; decks 000 and 003.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Methods ``run_testbed`` knows, and their parameters (defaults in ``_METHOD_DEFAULTS``).
METHODS = ("epsilon-greedy", "ucb", "softmax", "gradient")
_METHOD_DEFAULTS: dict[str, dict[str, Any]] = {
    "epsilon-greedy": {"epsilon": 0.1, "alpha": None, "initial": 0.0},
    "ucb": {"c": 2.0, "alpha": None, "initial": 0.0},
    "softmax": {"tau": 1.0, "alpha": None, "initial": 0.0},
    "gradient": {"alpha": 0.1, "baseline": True},
}
_ENV_DEFAULTS: dict[str, Any] = {
    "k": 10,
    "q_mean": 0.0,
    "q_std": 1.0,
    "reward_std": 1.0,
    "walk_std": 0.0,
}


def softmax(Q: ArrayLike, tau: float) -> NDArray[np.float64]:
    """Gibbs/Boltzmann action probabilities ``exp(Q/τ) / Σ exp(Q/τ)`` along the last axis.

    Deck 003's table: Q = (1, 2, -3) gives (0.0180, 0.9820, < 0.0001) at τ = 0.25 and
    (0.3366, 0.3400, 0.3234) at τ = 100.
    """
    tau = float(tau)
    if not tau > 0:
        raise ValueError(f"tau must be > 0, got {tau}")
    z = np.asarray(Q, dtype=np.float64) / tau
    z = np.exp(z - z.max(axis=-1, keepdims=True))  # shifted: no overflow at small τ
    return z / z.sum(axis=-1, keepdims=True)


def expected_max_reward(k: int = 10, q_mean: float = 0.0, q_std: float = 1.0) -> float:
    """E[max_a q*(a)] for k i.i.d. N(q_mean, q_std²) arms: the best average reward any
    method can reach on the stationary testbed, by numerical integration (not sampling):
    q_mean + q_std ∫ x · k φ(x) Φ(x)^(k-1) dx.  For k = 10: 1.5388."""
    from scipy import integrate, stats

    if int(k) != k or k < 1:
        raise ValueError(f"k must be a positive integer, got {k!r}")

    def x_times_density_of_max(x: float) -> float:
        return x * k * stats.norm.pdf(x) * stats.norm.cdf(x) ** (k - 1)

    value, _ = integrate.quad(x_times_density_of_max, -np.inf, np.inf, epsabs=1e-13, epsrel=1e-13)
    return float(q_mean + q_std * value)


@dataclass(frozen=True)
class TestbedResult:
    """Per-step averages over runs, with their standard errors (std over runs / √runs)."""

    __test__ = False  # not a pytest class

    method: str
    params: dict[str, Any]
    runs: int
    average_reward: NDArray[np.float64]
    average_reward_se: NDArray[np.float64]
    optimal_action: NDArray[np.float64]
    optimal_action_se: NDArray[np.float64]


def _check(name: str, value: Any, low: float, high: float, *, open_low: bool = False) -> float:
    value = float(value)
    ok = (low < value if open_low else low <= value) and value <= high
    if not ok:
        bracket = "(" if open_low else "["
        raise ValueError(f"{name} must be in {bracket}{low}, {high}], got {value}")
    return value


def _params(method: str, kwargs: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    if method not in METHODS:
        raise ValueError(f"method must be one of {list(METHODS)}, got {method!r}")
    known = set(_METHOD_DEFAULTS[method]) | set(_ENV_DEFAULTS)
    unknown = sorted(set(kwargs) - known)
    if unknown:
        raise TypeError(f"{method}: unknown parameter(s) {unknown}; known: {sorted(known)}")
    p = {**_METHOD_DEFAULTS[method], **{k: v for k, v in kwargs.items() if k not in _ENV_DEFAULTS}}
    env = {**_ENV_DEFAULTS, **{k: v for k, v in kwargs.items() if k in _ENV_DEFAULTS}}
    if int(env["k"]) != env["k"] or env["k"] < 2:
        raise ValueError(f"k must be an integer >= 2, got {env['k']!r}")
    for name in ("q_std", "reward_std", "walk_std"):
        _check(name, env[name], 0.0, np.inf)
    if "epsilon" in p:
        p["epsilon"] = _check("epsilon", p["epsilon"], 0.0, 1.0)
    if "c" in p:
        p["c"] = _check("c", p["c"], 0.0, np.inf)
    if "tau" in p and not float(p["tau"]) > 0:
        raise ValueError(f"tau must be > 0, got {p['tau']}")
    if p.get("alpha") is not None:
        p["alpha"] = _check("alpha", p["alpha"], 0.0, 1.0, open_low=True)
    return p, env


def _argmax_random_ties(Q: NDArray, u: NDArray) -> NDArray[np.intp]:
    # the book's greedy step breaks ties at random: among the maxima, the largest u wins
    return np.argmax(np.where(Q.max(axis=1, keepdims=True) == Q, u, -1.0), axis=1)


def _sample(probs: NDArray, u: NDArray) -> NDArray[np.intp]:
    # inverse-CDF sampling of one action per run; the min() guards float rounding at 1
    idx = (probs.cumsum(axis=1) < u[:, None]).sum(axis=1)
    return np.minimum(idx, probs.shape[1] - 1)


def run_testbed(
    method: str, runs: int = 2000, steps: int = 1000, seed: int = 0, **kwargs: Any
) -> TestbedResult:
    """Run ``method`` on ``runs`` independent bandit tasks for ``steps`` pulls each.

    Methods and parameters (Sutton & Barto section):

    * ``"epsilon-greedy"`` (2.2–2.6): ``epsilon``; ``alpha=None`` for sample averages
      Q ← Q + (R − Q)/N, or a constant step size; ``initial`` Q₁ (optimistic > 0). ε = 0 is
      the greedy method.
    * ``"ucb"`` (2.7): argmax Q + c √(ln t / N), untried arms first; ``c``, ``alpha``,
      ``initial``.
    * ``"softmax"`` (deck 003): Gibbs selection with temperature ``tau``; ``alpha``,
      ``initial``.
    * ``"gradient"`` (2.8): preferences H, π = softmax(H), H ← H + α (R − R̄)(1[a] − π),
      ``baseline`` R̄ the average of all rewards so far (False: R̄ = 0).

    Env keywords as in ``RLBasics/KArmedBandit-v0``: ``k``, ``q_mean`` (Figure 2.5 uses
    +4), ``q_std``, ``reward_std``, ``walk_std`` (non-stationary, Exercise 2.5).
    """
    p, env = _params(method, kwargs)
    if int(runs) != runs or runs < 1 or int(steps) != steps or steps < 1:
        raise ValueError(f"runs and steps must be positive integers, got {runs!r}, {steps!r}")
    task_seq, agent_seq = np.random.SeedSequence(seed).spawn(2)
    task, agent = np.random.default_rng(task_seq), np.random.default_rng(agent_seq)
    k, rows = int(env["k"]), np.arange(runs)
    q = env["q_mean"] + env["q_std"] * task.standard_normal((runs, k))
    Q = np.full((runs, k), float(p.get("initial", 0.0)))
    N = np.zeros((runs, k))
    H = np.zeros((runs, k))
    mean_reward = np.zeros(runs)
    rewards = np.empty((steps, runs))
    optimal = np.empty((steps, runs), dtype=bool)

    for t in range(steps):
        # ---- choose (agent stream: one array draw per kind of choice, in fixed order)
        if method == "epsilon-greedy":
            explore = agent.random(runs) < p["epsilon"]
            a = _argmax_random_ties(Q, agent.random((runs, k)))
            a = np.where(explore, agent.integers(0, k, runs), a)
        elif method == "ucb":
            with np.errstate(divide="ignore", invalid="ignore"):
                bonus = p["c"] * np.sqrt(np.log(t + 1) / N)  # N = 0: +inf, tried first
            a = _argmax_random_ties(np.where(N == 0, np.inf, Q + bonus), agent.random((runs, k)))
        elif method == "softmax":
            a = _sample(softmax(Q, p["tau"]), agent.random(runs))
        else:
            pi = softmax(H, 1.0)
            a = _sample(pi, agent.random(runs))
        # ---- the task pays (task stream)
        R = q[rows, a] + env["reward_std"] * task.standard_normal(runs)
        rewards[t] = R
        optimal[t] = q[rows, a] == q.max(axis=1)
        # ---- learn
        if method == "gradient":
            mean_reward += (R - mean_reward) / (t + 1)
            baseline = mean_reward if p["baseline"] else 0.0
            one_hot = np.zeros((runs, k))
            one_hot[rows, a] = 1.0
            H += p["alpha"] * (R - baseline)[:, None] * (one_hot - pi)
        else:
            N[rows, a] += 1
            step = 1.0 / N[rows, a] if p["alpha"] is None else p["alpha"]
            Q[rows, a] += step * (R - Q[rows, a])
        if env["walk_std"] > 0:
            q += env["walk_std"] * task.standard_normal((runs, k))

    se = np.sqrt(runs)
    return TestbedResult(
        method=method,
        params={**p, **env},
        runs=runs,
        average_reward=rewards.mean(axis=1),
        average_reward_se=rewards.std(axis=1, ddof=1) / se if runs > 1 else np.zeros(steps),
        optimal_action=optimal.mean(axis=1),
        optimal_action_se=optimal.std(axis=1, ddof=1) / se if runs > 1 else np.zeros(steps),
    )
