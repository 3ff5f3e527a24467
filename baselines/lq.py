"""Deck 001's learners on the scalar LQ system, judged by the exact return of every iterate.

    from baselines.lq import reinforce, simple_es, cma_es
    run = reinforce(LQSystem(), reward_to_go=True, baseline=True, normalize=True)
    run.thetas[-1], run.J[-1], run.J_star, run.iterations_to(0.01)

Each learner keeps the policy u = θ1·x + θ2 and samples trajectories through the same
vectorised :meth:`LQSystem.step <rl_envs.lq_system.LQSystem.step>` the env's ``step``
calls, action clip included (batched: all trajectories of an iteration advance together;
for the same noise a rollout is the env's episode). Its learning curve is not a sampled
estimate: ``J[k]`` is the exact expected return of the deterministic policy θ_k from
``lq_evaluate``, which ignores the clip: it is the env's return for laws that do not
saturate (every near-optimal one) and the unclipped linear law's value for those that do
(``-inf`` for the plain learners' θ ~ 10⁸, whose clipped episodes have a finite return).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import SEED_MAX, check_bool, check_int, check_real, check_seed
from rl_envs.envs.base import check_range
from rl_envs.lq_system import LQSystem
from rl_envs.solvers.lq import lq_best_stationary, lq_evaluate, lq_solve

#: Deck 001: "u_t ~ N(θ1 x_t + θ2, 0.1)". The deck writes the model's noise as
#: N(x_t, 0.1²), i.e. the second argument is a variance; read the same way, the policy's
#: variance is 0.1 and its standard deviation √0.1 ≈ 0.316.
DECK_POLICY_STD = math.sqrt(0.1)


@dataclass(frozen=True)
class LQRun:
    """One learner's run: θ after every update and the exact return of each.

    Attributes:
        method, params: what ran.
        thetas: (iterations + 1, 2), θ_0 first.
        J: (iterations + 1,) exact expected return of each θ_k (no exploration noise), by
            ``lq_evaluate``: on the unclipped system (see the module docstring).
        J_star: the exact optimum (time-varying Riccati gains).
        theta_best, J_best: the best *stationary* affine policy (what u = θ1 x + θ2 can
            reach without seeing t) and its return.
        diverged_at: the update from which the exact return stayed −∞ to the end (the
            unclipped loop's cost overflows float64, as for θ1 ~ 10⁸; θ that stops being
            finite counts as −∞ and ends the run); None if the last θ has a finite J.
            With the clip the sampled returns stay finite, so a diverged run goes on: its
            clipped episodes are those of a saturating law (u = ±max_action).
    """

    method: str
    params: dict[str, Any]
    thetas: NDArray[np.float64]
    J: NDArray[np.float64]
    J_star: float
    theta_best: NDArray[np.float64]
    J_best: float
    diverged_at: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def iterations_to(self, tolerance: float = 0.01) -> int | None:
        """The first iteration k with J(θ_k) within ``tolerance`` (relative) of J*."""
        ok = np.flatnonzero(self.J_star * (1 + tolerance) <= self.J)
        return int(ok[0]) if ok.size else None

    def summary(self) -> dict[str, Any]:
        k = self.iterations_to(0.01)
        return {
            "method": self.method,
            "params": self.params,
            "iterations": int(self.thetas.shape[0] - 1),
            "theta": self.thetas[-1].tolist(),
            "J": float(self.J[-1]),
            "theta_star_stationary": self.theta_best.tolist(),
            "J_star_stationary": self.J_best,
            "J_star": self.J_star,
            "normalized_score": float(self.J_star / self.J[-1]) if self.J[-1] < 0 else 1.0,
            "iterations_to_1pct": k,
            "diverged_at": self.diverged_at,
        }


def rollout(
    system: LQSystem,
    theta: ArrayLike,
    x0: ArrayLike,
    eps: ArrayLike,
    eta: ArrayLike | None = None,
    policy_std: float = 0.0,
) -> dict[str, NDArray[np.float64]]:
    """Trajectories of u_t = θ1 x_t + θ2 + policy_std·η_t for given noise, all at once.

    ``x0`` is (n,), ``eps`` (T, n) the standard normal transition noise, ``eta`` (T, n)
    the policy's standard normal noise (needed when ``policy_std`` > 0); ``theta`` is (2,)
    for all or (n, 2) one per trajectory. Each step is ``system.step`` (the env's step,
    clip included). Returns x, u, r of shape (T, n): the state, the *sampled* control
    (before the clip: what π put its density on) and the reward of the clipped control.
    """
    x = np.asarray(x0, dtype=np.float64)
    eps = np.asarray(eps, dtype=np.float64)
    horizon, n = eps.shape
    theta = np.broadcast_to(np.asarray(theta, dtype=np.float64), (n, 2))
    if policy_std > 0 and eta is None:
        raise ValueError("eta (the policy noise, shape (T, n)) is needed when policy_std > 0")
    xs, us, rs = (np.empty((horizon, n)) for _ in range(3))
    with np.errstate(over="ignore", invalid="ignore"):  # divergence is checked by callers
        for t in range(horizon):
            u = theta[:, 0] * x + theta[:, 1]
            if policy_std > 0:
                u = u + policy_std * np.asarray(eta[t], dtype=np.float64)
            xs[t], us[t] = x, u
            x, rs[t] = system.step(x, u, eps[t])
    return {"x": xs, "u": us, "r": rs}


def rollout_returns(
    system: LQSystem,
    theta: ArrayLike,
    horizon: int,
    rng: np.random.Generator,
    n: int,
    policy_std: float = 0.0,
) -> dict[str, NDArray[np.float64]]:
    """``n`` trajectories at once of u = θ1 x + θ2 + policy_std·η (:func:`rollout`), with
    the noise drawn from ``rng``: x₀ for all, then per step η (if ``policy_std`` > 0) and
    ε. With n = 1 and no policy noise the draws are the env's, in its order: ``rng =
    np.random.default_rng(s)`` gives the episode of ``env.reset(seed=s)``."""
    x0 = system.initial_state(rng, n)
    if policy_std > 0:
        noise = rng.standard_normal((horizon, 2, n))  # the same stream as per-step draws
        return rollout(system, theta, x0, noise[:, 1], noise[:, 0], policy_std)
    return rollout(system, theta, x0, rng.standard_normal((horizon, n)))


def _truth(system: LQSystem, horizon: int) -> tuple[float, NDArray[np.float64], float]:
    J_star = lq_solve(system, horizon=horizon).expected_return
    theta_best, J_best = lq_best_stationary(system, horizon=horizon)
    return J_star, theta_best, J_best


def _positive_int(name: str, value: int) -> int:
    return check_int(name, value, low=1)


def _theta0(theta0: ArrayLike) -> NDArray[np.float64]:
    """The starting (θ1, θ2): two finite numbers (not strings, not booleans)."""
    try:
        theta = np.array([check_real("theta0", v) for v in theta0], dtype=np.float64)
    except (TypeError, ValueError):
        theta = None
    if theta is None or theta.shape != (2,):
        raise ValueError(f"theta0 must be two finite numbers, got {theta0!r}")
    return theta


def _run(
    method: str,
    params: dict[str, Any],
    system: LQSystem,
    horizon: int,
    theta0: ArrayLike,
    iterations: int,
    update: Any,
) -> LQRun:
    """Drive ``update(k, θ) -> θ'`` for ``iterations`` steps, judging every iterate."""
    iterations = _positive_int("iterations", iterations)
    theta = _theta0(theta0)
    thetas, J = [theta.copy()], [lq_evaluate(system, theta, horizon=horizon)]
    stopped = False
    for k in range(iterations):
        theta = update(k, theta)
        if not np.isfinite(theta).all():
            stopped = True
            break
        thetas.append(theta.copy())
        J.append(lq_evaluate(system, theta, horizon=horizon))
    finite = np.isfinite(J + [-math.inf] * stopped)  # a θ that stopped being finite: −∞
    # diverged at the update after the last finite J (0 if even θ0's J is −∞)
    diverged = None if finite[-1] else int(np.flatnonzero(np.r_[True, finite])[-1])
    J_star, theta_best, J_best = _truth(system, horizon)
    return LQRun(
        method, params, np.array(thetas), np.array(J), J_star, theta_best, J_best, diverged
    )


# ---------------------------------------------------------------------------- REINFORCE
def reinforce(
    system: LQSystem | None = None,
    *,
    horizon: int = 50,
    iterations: int = 200,
    alpha: float = 0.1,
    n_trajectories: int = 50,
    policy_std: float = DECK_POLICY_STD,
    theta0: ArrayLike = (0.0, 0.0),
    reward_to_go: bool = False,
    baseline: bool = False,
    normalize: bool = False,
    seed: int = 0,
) -> LQRun:
    """REINFORCE as deck 001 gives it, with the usual variance reductions as options.

    Per iteration: N trajectories of T steps with u_t ~ N(θ1 x_t + θ2, policy_std²), the
    gradient (1/N) Σ_i Σ_t ∇log π(u_t|x_t) · G_t, and θ ← θ + α·∇J. The deck's plain
    version uses G_t = Σ_t r (the whole return) for every t. Options:

    * ``reward_to_go``: G_t = Σ_{t' ≥ t} r_{t'} (rewards before t do not depend on u_t).
    * ``baseline``: subtract the mean over the N trajectories of G_t (per t).
    * ``normalize``: step along the unit gradient, θ ← θ + α_k ∇J / ‖∇J‖ with
      α_k = α / √(k + 1); the step length no longer scales with the returns (10^6 at θ =
      0, where the open loop a = 1.1 is unstable) or with ∇log π ∝ 1/σ².

    With ∇log π = (u − μ)/σ² · (x, 1), the plain gradient at θ = 0 is of order 10^9, so
    with α = 0.1 the first step is a leap to an unstable policy: that is why it struggles.
    """
    system = system or LQSystem()
    n = _positive_int("n_trajectories", n_trajectories)
    alpha = check_range("alpha", alpha, 0.0, math.inf, open_low=True)
    std = check_range("policy_std", policy_std, 0.0, math.inf, open_low=True)
    reward_to_go = check_bool("reward_to_go", reward_to_go)
    baseline = check_bool("baseline", baseline)
    normalize, seed = check_bool("normalize", normalize), check_seed("seed", seed)
    _positive_int("iterations", iterations)
    horizon, theta0 = _positive_int("horizon", horizon), _theta0(theta0)
    rng = np.random.default_rng(seed)
    params = dict(alpha=alpha, n_trajectories=n, policy_std=std, reward_to_go=reward_to_go,
                  baseline=baseline, normalize=normalize, seed=seed)  # fmt: skip

    def update(k: int, theta: NDArray) -> NDArray:
        tr = rollout_returns(system, theta, horizon, rng, n, std)
        with np.errstate(over="ignore", invalid="ignore"):
            score = (tr["u"] - (theta[0] * tr["x"] + theta[1])) / std**2  # ∂log π/∂μ
            if reward_to_go:
                G = np.cumsum(tr["r"][::-1], axis=0)[::-1]
            else:
                G = np.broadcast_to(tr["r"].sum(axis=0), tr["r"].shape)
            if baseline:
                G = G - G.mean(axis=1, keepdims=True)
            grad = np.array([(score * tr["x"] * G).sum(0).mean(), (score * G).sum(0).mean()])
            if normalize:
                norm = np.linalg.norm(grad)
                step = alpha / math.sqrt(k + 1) * grad / norm if norm > 0 else 0 * grad
            else:
                step = alpha * grad
            return theta + step

    return _run("reinforce", params, system, horizon, theta0, iterations, update)


# ---------------------------------------------------------------------------- Simple ES
def simple_es(
    system: LQSystem | None = None,
    *,
    horizon: int = 50,
    iterations: int = 200,
    alpha: float = 0.1,
    population: int = 50,
    sigma: float = 0.05,
    theta0: ArrayLike = (0.0, 0.0),
    mirrored: bool = False,
    fitness_shaping: bool = False,
    seed: int = 0,
) -> LQRun:
    """Simple ES (random finite differences) as deck 001 gives it, with the deck's
    "practical tweaks" as options.

    Per iteration: N perturbations ε_i ~ N(0, σ² I), one trajectory of the deterministic
    policy θ + ε_i each, Δθ = Σ_i ε_i r(τ_{θ+ε_i}) and θ ← θ + α Δθ. Options:

    * ``mirrored``: N/2 perturbations and their negatives (antithetic sampling).
    * ``fitness_shaping``: returns replaced by their centred ranks, (rank / (N−1)) − ½,
      so the step no longer scales with the returns.
    """
    system = system or LQSystem()
    n = _positive_int("population", population)
    mirrored, fitness_shaping = (
        check_bool("mirrored", mirrored),
        check_bool("fitness_shaping", fitness_shaping),
    )
    seed = check_seed("seed", seed)
    _positive_int("iterations", iterations)
    horizon, theta0 = _positive_int("horizon", horizon), _theta0(theta0)
    if mirrored and n % 2:
        raise ValueError(f"population must be even when mirrored, got {n}")
    alpha = check_range("alpha", alpha, 0.0, math.inf, open_low=True)
    sigma = check_range("sigma", sigma, 0.0, math.inf, open_low=True)
    rng = np.random.default_rng(seed)
    params = dict(alpha=alpha, population=n, sigma=sigma, mirrored=mirrored,
                  fitness_shaping=fitness_shaping, seed=seed)  # fmt: skip

    def update(k: int, theta: NDArray) -> NDArray:
        eps = sigma * rng.standard_normal((n // 2 if mirrored else n, 2))
        if mirrored:
            eps = np.concatenate([eps, -eps])
        r = rollout_returns(system, theta + eps, horizon, rng, n)["r"].sum(axis=0)
        if fitness_shaping:
            ranks = np.empty(n)
            ranks[np.argsort(r, kind="stable")] = np.arange(n)
            r = ranks / (n - 1) - 0.5
        with np.errstate(over="ignore", invalid="ignore"):
            return theta + alpha * (eps * r[:, None]).sum(axis=0)

    return _run("es", params, system, horizon, theta0, iterations, update)


# ---------------------------------------------------------------------------- CMA-ES
def cma_es(
    system: LQSystem | None = None,
    *,
    horizon: int = 50,
    iterations: int = 60,
    population: int = 50,
    sigma0: float = 0.5,
    theta0: ArrayLike = (0.0, 0.0),
    seed: int = 0,
) -> LQRun:
    """CMA-ES from the ``cma`` package (Hansen's reference implementation): per iteration
    ``population`` parameter vectors θ_i ~ N(m, σ² C), one sampled return each; the
    learning curve follows the mean m."""
    import cma

    system = system or LQSystem()
    n = _positive_int("population", population)
    sigma0 = check_range("sigma0", sigma0, 0.0, math.inf, open_low=True)
    seed = check_seed("seed", seed)
    _positive_int("iterations", iterations)
    horizon, theta0 = _positive_int("horizon", horizon), _theta0(theta0)
    rng = np.random.default_rng(seed)
    # cma seeds NumPy's legacy generator (0..2**32 - 1) and takes 0 for "from the clock":
    # seed + 1, with the largest seed wrapped to 1
    es = cma.CMAEvolutionStrategy(
        list(np.asarray(theta0, dtype=float)),
        sigma0,
        {"popsize": n, "seed": seed % SEED_MAX + 1, "verbose": -9, "tolfun": 0, "tolx": 0,
         "tolflatfitness": 10**9, "tolstagnation": 10**9},
    )  # fmt: skip
    params = dict(population=n, sigma0=sigma0, seed=seed)

    def update(k: int, theta: NDArray) -> NDArray:
        candidates = np.array(es.ask())
        r = rollout_returns(system, candidates, horizon, rng, n)["r"].sum(axis=0)
        cost = np.where(np.isfinite(r), -r, np.inf)  # cma minimises
        es.tell(list(candidates), list(np.minimum(cost, 1e300)))
        return np.array(es.mean, dtype=np.float64)

    return _run("cma", params, system, horizon, theta0, iterations, update)


# ---------------------------------------------------------------------------- the deck's runs
#: What ``rlbasics lq --method M`` runs: the deck's plain version first, then the tweaks.
VARIANTS: dict[str, list[tuple[str, Any, dict[str, Any]]]] = {
    "reinforce": [
        ("deck: plain", reinforce, {}),
        ("reward-to-go + baseline", reinforce, {"reward_to_go": True, "baseline": True}),
        (
            "reward-to-go + baseline + normalised step",
            reinforce,
            {"reward_to_go": True, "baseline": True, "normalize": True},
        ),
    ],
    "es": [
        ("deck: plain", simple_es, {}),
        ("mirrored", simple_es, {"mirrored": True}),
        ("mirrored + fitness shaping", simple_es, {"mirrored": True, "fitness_shaping": True}),
    ],
    "cma": [("CMA-ES (cma package)", cma_es, {})],
}


def run_variants(
    method: str, *, iterations: int | None = None, seed: int = 0, system: LQSystem | None = None
) -> dict[str, LQRun]:
    """Every variant of ``method`` ("reinforce", "es", "cma") with the deck's settings."""
    if method not in VARIANTS:
        raise ValueError(f"method must be one of {list(VARIANTS)}, got {method!r}")
    seed = check_seed("seed", seed)  # before the first variant runs
    if iterations is not None:
        iterations = _positive_int("iterations", iterations)
    extra = {} if iterations is None else {"iterations": iterations}
    return {
        label: fn(system, seed=seed, **kwargs, **extra) for label, fn, kwargs in VARIANTS[method]
    }
