"""The lectures' model-free tabular learners (decks 000–002; Sutton & Barto chapters 5–7).

Every learner here is model-free: it sees only what ``env.reset`` and ``env.step`` return
(the state, the reward, the end flags, and ``info["action_mask"]`` where actions depend on
the state), and draws its own random numbers from one ``np.random.Generator``. Any env whose
observations are state indices works; the RLBasics tabular envs also have the exact model
that :class:`~baselines.truth.TabularTruth` judges the result with.

    import gymnasium as gym, numpy as np, rl_envs
    from baselines.tabular import q_learning
    env = gym.make("RLBasics/ThreeStateMDP-v0")
    result = q_learning(env, steps=10_000, rng=np.random.default_rng(0), epsilon=1.0,
                        alpha=0.05, alpha_decay=0.005)       # Géron's run, Figure 18-9
    result.Q

The budget is environment steps, as for Stable-Baselines3. Episodes end when the env says
``terminated`` (the successor's value is 0) or ``truncated`` (a time limit: TD methods
bootstrap from the successor, as the task goes on). Monte Carlo methods cannot bootstrap: on
a truncated episode they use a visit only if the discounted weight of the return it misses,
``γ^(steps left)``, is at most ``tail_tol`` (so with γ = 0.9 and a 100-step limit, the first
35 steps' returns); under γ = 1 no visit of a truncated episode is used.

Step sizes decay as ``α = alpha / (1 + alpha_decay · n)`` with ``n`` the number of earlier
updates of the same entry (of ``(s, a)`` for action values, of ``s`` for state values), the
Robbins–Monro schedule of S&B 2.7 (``alpha_decay = 1, alpha = 1``: the sample average).
Géron's Q-learning decays with the global step count instead; per-entry counts give every
entry the same schedule however rarely it is visited. (``alpha=None`` in the Monte Carlo
methods: sample averages, ``1/N``.) ε decays linearly from
``epsilon`` to ``epsilon_final`` over ``epsilon_decay_steps`` (constant when those are None).
Greedy choices break ties uniformly at random among the available actions.

The defaults (``alpha=0.5, alpha_decay=0.01``, ε = 0.1) are ours, not the decks', and are
not tuned per env: the tests pin where they (or the settings named there) reach the exact
values in 10^5 steps, and the README's table shows every learner on every env.

References: Sutton & Barto (2018): first-visit MC prediction (5.1), Monte Carlo ES (5.3),
on-policy first-visit MC control for ε-soft policies (5.4), TD(0) (6.1), SARSA (6.4),
Q-learning (6.5), n-step TD (7.1). Géron, Hands-On ML, ch. 18: Equations 18-4 (TD), 18-5
(Q-learning) and 18-6 (Q-learning with an exploration function).
"""

from __future__ import annotations

import contextlib
import inspect
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.truth import Learned
from rl_envs.checks import check_bool, check_gamma, check_int
from rl_envs.envs.base import check_range

#: Called with (steps taken, what the learner knows now) every ``eval_freq`` steps, at step
#: 0 and at the end.
Callback = Callable[[int, Learned], None]


@dataclass(frozen=True)
class TabularResult:
    """What a tabular learner ends with.

    Attributes:
        algo: the learner's name (a key of :data:`LEARNERS`).
        Q: ``(S, A)`` action values (control learners), else None.
        V: ``(S,)`` state values (prediction learners), else None.
        policy: ``(S, A)`` the policy a prediction learner evaluated, else None.
        visits: ``(S, A)`` how often each action was taken in each state.
        steps: environment steps taken.
        episodes: episodes finished (terminated or truncated).
    """

    algo: str
    Q: NDArray[np.float64] | None
    V: NDArray[np.float64] | None
    policy: NDArray[np.float64] | None
    visits: NDArray[np.int64]
    steps: int
    episodes: int

    def learned(self) -> Learned:
        """What :meth:`TabularTruth.judge <baselines.truth.TabularTruth.judge>` takes."""
        return _learned(self.Q, self.V, self.policy)


def _learned(Q: NDArray | None, V: NDArray | None, policy: NDArray | None) -> Learned:
    if Q is not None:
        return Learned(Q=Q.copy())
    return Learned(V=V.copy(), evaluates=policy)


# ---------------------------------------------------------------------------- plumbing
class _Schedule:
    """α_n = alpha / (1 + decay·n) and ε_t linear from start to final over decay_steps."""

    def __init__(
        self,
        alpha: float | None,
        alpha_decay: float,
        epsilon: float,
        epsilon_final: float | None,
        epsilon_decay_steps: int | None,
    ) -> None:
        self.alpha = None if alpha is None else check_range("alpha", alpha, 0.0, 1.0, open_low=True)
        self.alpha_decay = check_range("alpha_decay", alpha_decay, 0.0, math.inf)
        self.epsilon = check_range("epsilon", epsilon, 0.0, 1.0)
        if (epsilon_final is None) != (epsilon_decay_steps is None):
            raise ValueError("epsilon_final and epsilon_decay_steps must be given together")
        self.epsilon_final = (
            self.epsilon
            if epsilon_final is None
            else check_range("epsilon_final", epsilon_final, 0.0, 1.0)
        )
        self.decay_steps = (
            1
            if epsilon_decay_steps is None
            else _positive("epsilon_decay_steps", epsilon_decay_steps)
        )

    def step_size(self, n: int) -> float:
        return self.alpha / (1.0 + self.alpha_decay * n)

    def eps(self, t: int) -> float:
        frac = min(1.0, t / self.decay_steps)
        return self.epsilon + frac * (self.epsilon_final - self.epsilon)


def _positive(name: str, value: int) -> int:
    return check_int(name, value, low=1)


class _Run:
    """The env, the random numbers and the step budget of one learner run."""

    def __init__(
        self,
        env: gym.Env,
        steps: int,
        rng: np.random.Generator,
        gamma: float | None,
        callback: Callback | None,
        eval_freq: int | None,
    ) -> None:
        if not isinstance(env.observation_space, gym.spaces.Discrete):
            raise TypeError(
                f"tabular learners need a Discrete observation space, got {env.observation_space}"
            )
        if not isinstance(env.action_space, gym.spaces.Discrete):
            raise TypeError(
                f"tabular learners need a Discrete action space, got {env.action_space}"
            )
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.env = env
        self.S = int(env.observation_space.n)
        self.A = int(env.action_space.n)
        self.budget = _positive("steps", steps)
        self.rng = rng
        if gamma is None:
            gamma = getattr(env.unwrapped, "gamma", None)
            if gamma is None:
                raise ValueError("gamma is required: the env has no textbook gamma")
        self.gamma = check_gamma(gamma)
        self.callback = callback
        self.eval_freq = self.budget if eval_freq is None else _positive("eval_freq", eval_freq)
        self.t = 0
        self.episodes = 0
        self.visits = np.zeros((self.S, self.A), np.int64)
        self.all_actions = np.arange(self.A)
        self._seeded = False

    @property
    def done(self) -> bool:
        return self.t >= self.budget

    def reset(self, state: int | None = None) -> tuple[int, NDArray[np.intp]]:
        seed = None if self._seeded else int(self.rng.integers(2**63))
        self._seeded = True
        options = None if state is None else {"state": state}
        s, info = self.env.reset(seed=seed, options=options)
        return int(s), self._available(info)

    def step(self, s: int, a: int) -> tuple[int, float, bool, bool, NDArray[np.intp]]:
        t, r, terminated, truncated, info = self.env.step(a)
        self.visits[s, a] += 1
        self.t += 1
        budget_hit = self.done
        if terminated or truncated or budget_hit:
            self.episodes += 1
        return (
            int(t),
            float(r),
            bool(terminated),
            bool(truncated or budget_hit),
            self._available(info),
        )

    def _available(self, info: dict[str, Any]) -> NDArray[np.intp]:
        mask = info.get("action_mask")
        return self.all_actions if mask is None else np.flatnonzero(mask)

    def report(self, read: Callable[[], Learned], force: bool = False) -> None:
        """Hand the callback a snapshot at step 0, every ``eval_freq`` steps and at the end."""
        if self.callback is not None and (force or self.t % self.eval_freq == 0):
            self.callback(self.t, read())

    def result(self, algo: str, Q=None, V=None, policy=None) -> TabularResult:
        return TabularResult(algo, Q, V, policy, self.visits, self.t, self.episodes)

    # ------------------------------------------------------------------ action choice
    def random_action(self, available: NDArray[np.intp]) -> int:
        return int(available[self.rng.integers(available.size)])

    def greedy(self, values: NDArray[np.float64], available: NDArray[np.intp]) -> int:
        v = values[available]
        best = available[v == v.max()]
        return int(best[0]) if best.size == 1 else int(best[self.rng.integers(best.size)])

    def epsilon_greedy(self, values: NDArray, available: NDArray[np.intp], epsilon: float) -> int:
        if self.rng.random() < epsilon:
            return self.random_action(available)
        return self.greedy(values, available)

    def sample(self, probs: NDArray[np.float64]) -> int:
        return int(np.searchsorted(np.cumsum(probs), self.rng.random() * probs.sum(), side="right"))


def _policy(run: _Run, policy: ArrayLike | None) -> NDArray[np.float64]:
    """A prediction learner's target policy as (S, A) probabilities (default: uniform over the
    actions the env makes available, read from the model's mask when it has one)."""
    if policy is None:
        mask = getattr(getattr(run.env, "unwrapped", run.env), "model", None)
        mask = np.ones((run.S, run.A), bool) if mask is None else mask.action_mask
        return mask / mask.sum(axis=1, keepdims=True)
    pi = np.asarray(policy)
    if pi.dtype.kind not in "iuf":  # strings, booleans, objects: not actions or probabilities
        raise ValueError(
            f"policy must be ({run.S},) actions or ({run.S}, {run.A}) probabilities, got {policy!r}"
        )
    pi = pi.astype(float)
    if pi.shape == (run.S,):
        if not (np.isin(pi, np.arange(run.A))).all():
            raise ValueError(
                f"policy as ({run.S},) actions must hold integers in 0..{run.A - 1}, got {policy!r}"
            )
        pi = np.eye(run.A)[pi.astype(int)]
    if (
        pi.shape != (run.S, run.A)
        or not np.isfinite(pi).all()
        or (pi < 0).any()
        or not np.allclose(pi.sum(axis=1), 1.0)
    ):
        raise ValueError(
            f"policy must be ({run.S},) actions or ({run.S}, {run.A}) probabilities with rows "
            "summing to 1"
        )
    return pi


def _usable(gamma: float, tail_tol: float, length: int, truncated: bool) -> int:
    """How many leading steps of an episode have a Monte Carlo return missing at most
    ``tail_tol`` of discounted weight (all of them when it terminated)."""
    if not truncated:
        return length
    if gamma == 1.0:
        return 0
    if gamma == 0.0:
        return length
    missing = math.ceil(math.log(tail_tol) / math.log(gamma))  # γ^missing <= tail_tol
    return max(0, length - missing + 1)


# ---------------------------------------------------------------------------- Monte Carlo
def mc_prediction(
    env: gym.Env,
    policy: ArrayLike | None = None,
    *,
    steps: int,
    rng: np.random.Generator,
    gamma: float | None = None,
    first_visit: bool = True,
    alpha: float | None = None,
    tail_tol: float = 1e-3,
    callback: Callback | None = None,
    eval_freq: int | None = None,
) -> TabularResult:
    """First-visit (or every-visit) Monte Carlo prediction of ``v_π`` (S&B 5.1).

    ``policy``: ``(S,)`` actions or ``(S, A)`` probabilities; default uniform over the
    available actions. ``alpha=None`` averages the returns (S&B); a number gives the deck's
    constant-α update ``V(S_t) ← V(S_t) + α (G_t − V(S_t))``.
    """
    run = _Run(env, steps, rng, gamma, callback, eval_freq)
    first_visit = check_bool("first_visit", first_visit)
    pi = _policy(run, policy)
    if alpha is not None:
        alpha = check_range("alpha", alpha, 0.0, 1.0, open_low=True)
    tail_tol = check_range("tail_tol", tail_tol, 0.0, 1.0, open_low=True)
    V, N = np.zeros(run.S), np.zeros(run.S)
    run.report(lambda: _learned(None, V, pi), force=True)
    while not run.done:
        s, _ = run.reset()
        states, rewards = [], []
        while True:
            a = run.sample(pi[s])
            t, r, terminated, truncated, _ = run.step(s, a)
            states.append(s)
            rewards.append(r)
            run.report(lambda: _learned(None, V, pi))
            s = t
            if terminated or truncated:
                break
        usable = _usable(run.gamma, tail_tol, len(states), truncated and not terminated)
        _mc_backup(V, N, states, rewards, run.gamma, usable, first_visit, alpha)
    run.report(lambda: _learned(None, V, pi), force=True)
    return run.result("mc" if first_visit else "mc-every-visit", V=V, policy=pi)


def _mc_backup(
    table: NDArray[np.float64],
    counts: NDArray[np.float64],
    keys: list,
    rewards: list[float],
    gamma: float,
    usable: int,
    first_visit: bool,
    alpha: float | None,
    *,
    average: bool = True,
) -> None:
    """One episode's Monte Carlo updates of ``table`` (``V`` by state, ``Q`` by ``(s, a)``):
    the returns ``G_i = r_i + γ G_{i+1}`` from the last step back, each used at the first
    (or every) visit of its key among the first ``usable`` steps. ``alpha=None``: the sample
    average (``average=True`` multiplies by ``1/N``, as MC prediction does; ``False`` divides
    by ``N``, as MC control does); a number: constant-α. The batched learners
    (:mod:`baselines.batched`) call it for each seed's episode, so both share one rule."""
    first = _first_visits(keys) if first_visit else None
    G = 0.0
    for i in range(len(keys) - 1, -1, -1):
        G = gamma * G + rewards[i]
        if i < usable and (first is None or first[keys[i]] == i):
            x = keys[i]
            counts[x] += 1
            if not average:
                table[x] += (G - table[x]) / counts[x]
            else:
                table[x] += (G - table[x]) * (1.0 / counts[x] if alpha is None else alpha)


def _first_visits(keys: list) -> dict:
    first: dict = {}
    for i, k in enumerate(keys):
        first.setdefault(k, i)
    return first


def _mc_control_settings(
    exploring_starts: bool, epsilon: float, first_visit: bool, tail_tol: float
) -> tuple[bool, float, bool, float]:
    """Monte Carlo control's settings, checked (ε is 0 with exploring starts: greedy after
    the random first action). The batched learners check theirs with this too."""
    exploring_starts = check_bool("exploring_starts", exploring_starts)
    first_visit = check_bool("first_visit", first_visit)
    tail_tol = check_range("tail_tol", tail_tol, 0.0, 1.0, open_low=True)
    epsilon = 0.0 if exploring_starts else check_range("epsilon", epsilon, 0.0, 1.0)
    return exploring_starts, epsilon, first_visit, tail_tol


def mc_control(
    env: gym.Env,
    *,
    steps: int,
    rng: np.random.Generator,
    gamma: float | None = None,
    exploring_starts: bool = False,
    epsilon: float = 0.1,
    first_visit: bool = True,
    tail_tol: float = 1e-3,
    callback: Callback | None = None,
    eval_freq: int | None = None,
) -> TabularResult:
    """Monte Carlo control with sample-average ``Q`` (S&B 5.3 and 5.4).

    ``exploring_starts=True``: Monte Carlo ES: every episode starts in a uniformly random
    non-terminal state (``env.reset(options={"state": s})``) with a uniformly random
    available first action, then follows the greedy policy. Otherwise on-policy ε-soft
    control: episodes start as the env starts them and follow ε-greedy in ``Q``.
    """
    run = _Run(env, steps, rng, gamma, callback, eval_freq)
    exploring_starts, epsilon, first_visit, tail_tol = _mc_control_settings(
        exploring_starts, epsilon, first_visit, tail_tol
    )
    starts = None
    if exploring_starts:
        model = getattr(env.unwrapped, "model", None)
        if model is None:
            raise TypeError("exploring starts need an env that can start in any state (a model)")
        starts = np.flatnonzero(~model.terminal)
    Q, N = np.zeros((run.S, run.A)), np.zeros((run.S, run.A))
    run.report(lambda: _learned(Q, None, None), force=True)
    while not run.done:
        if starts is not None:
            s, available = run.reset(int(starts[rng.integers(starts.size)]))
            a = run.random_action(available)
        else:
            s, available = run.reset()
            a = run.epsilon_greedy(Q[s], available, epsilon)
        pairs, rewards = [], []
        while True:
            t, r, terminated, truncated, available = run.step(s, a)
            pairs.append((s, a))
            rewards.append(r)
            run.report(lambda: _learned(Q, None, None))
            if terminated or truncated:
                break
            s, a = t, run.epsilon_greedy(Q[t], available, epsilon)
        usable = _usable(run.gamma, tail_tol, len(pairs), truncated and not terminated)
        _mc_backup(Q, N, pairs, rewards, run.gamma, usable, first_visit, None, average=False)
    run.report(lambda: _learned(Q, None, None), force=True)
    return run.result("mc-es" if exploring_starts else "mc-control", Q=Q)


# ---------------------------------------------------------------------------- TD prediction
def td0_prediction(
    env: gym.Env,
    policy: ArrayLike | None = None,
    *,
    steps: int,
    rng: np.random.Generator,
    gamma: float | None = None,
    alpha: float = 0.5,
    alpha_decay: float = 0.01,
    callback: Callback | None = None,
    eval_freq: int | None = None,
) -> TabularResult:
    """TD(0) prediction of ``v_π`` (S&B 6.1; Géron Equation 18-4):
    ``V(s) ← V(s) + α [r + γ V(s') − V(s)]``, with ``V(s') = 0`` when ``s'`` is terminal."""
    return n_step_td(
        env,
        policy,
        n=1,
        steps=steps,
        rng=rng,
        gamma=gamma,
        alpha=alpha,
        alpha_decay=alpha_decay,
        callback=callback,
        eval_freq=eval_freq,
        _algo="td0",
    )


def n_step_td(
    env: gym.Env,
    policy: ArrayLike | None = None,
    *,
    n: int = 4,
    steps: int,
    rng: np.random.Generator,
    gamma: float | None = None,
    alpha: float = 0.5,
    alpha_decay: float = 0.01,
    callback: Callback | None = None,
    eval_freq: int | None = None,
    _algo: str = "n-step-td",
) -> TabularResult:
    """n-step TD prediction of ``v_π`` (S&B 7.1): the target is the n-step return
    ``G_{t:t+n} = R_{t+1} + … + γ^{n−1} R_{t+n} + γ^n V(S_{t+n})`` (shorter at the end of
    an episode, bootstrapping from the last state when the episode was truncated)."""
    run = _Run(env, steps, rng, gamma, callback, eval_freq)
    n = _positive("n", n)
    pi = _policy(run, policy)
    lr = _Schedule(alpha, alpha_decay, 0.0, None, None)
    g = run.gamma
    V = np.zeros(run.S)
    updates = np.zeros(run.S, np.int64)
    run.report(lambda: _learned(None, V, pi), force=True)
    while not run.done:
        s, _ = run.reset()
        window: deque[tuple[int, float]] = deque()  # (S_τ, R_{τ+1}) not yet updated
        while True:
            a = run.sample(pi[s])
            t, r, terminated, truncated, _ = run.step(s, a)
            window.append((s, r))
            end = terminated or truncated
            if len(window) == n or end:
                tail = 0.0 if terminated else V[t]
                while window and (len(window) == n or end):
                    G = tail
                    for _, rk in reversed(window):
                        G = rk + g * G
                    x = window.popleft()[0]
                    V[x] += lr.step_size(updates[x]) * (G - V[x])
                    updates[x] += 1
            run.report(lambda: _learned(None, V, pi))
            s = t
            if end:
                break
    run.report(lambda: _learned(None, V, pi), force=True)
    return run.result(_algo, V=V, policy=pi)


# ---------------------------------------------------------------------------- TD control
def sarsa(
    env: gym.Env,
    *,
    steps: int,
    rng: np.random.Generator,
    gamma: float | None = None,
    alpha: float = 0.5,
    alpha_decay: float = 0.01,
    epsilon: float = 0.1,
    epsilon_final: float | None = None,
    epsilon_decay_steps: int | None = None,
    callback: Callback | None = None,
    eval_freq: int | None = None,
) -> TabularResult:
    """SARSA, on-policy TD control with ε-greedy actions (S&B 6.4):
    ``Q(S, A) ← Q(S, A) + α [R + γ Q(S', A') − Q(S, A)]``."""
    run = _Run(env, steps, rng, gamma, callback, eval_freq)
    sched = _Schedule(alpha, alpha_decay, epsilon, epsilon_final, epsilon_decay_steps)
    g = run.gamma
    Q = np.zeros((run.S, run.A))
    run.report(lambda: _learned(Q, None, None), force=True)
    while not run.done:
        s, available = run.reset()
        a = run.epsilon_greedy(Q[s], available, sched.eps(run.t))
        while True:
            t, r, terminated, truncated, available = run.step(s, a)
            a_next = run.epsilon_greedy(Q[t], available, sched.eps(run.t))
            target = r if terminated else r + g * Q[t, a_next]
            Q[s, a] += sched.step_size(run.visits[s, a] - 1) * (target - Q[s, a])
            run.report(lambda: _learned(Q, None, None))
            if terminated or truncated:
                break
            s, a = t, a_next
    run.report(lambda: _learned(Q, None, None), force=True)
    return run.result("sarsa", Q=Q)


def q_learning(
    env: gym.Env,
    *,
    steps: int,
    rng: np.random.Generator,
    gamma: float | None = None,
    alpha: float = 0.5,
    alpha_decay: float = 0.01,
    epsilon: float = 0.1,
    epsilon_final: float | None = None,
    epsilon_decay_steps: int | None = None,
    kappa: float | None = None,
    callback: Callback | None = None,
    eval_freq: int | None = None,
) -> TabularResult:
    """Q-learning, off-policy TD control (S&B 6.5; Géron Equation 18-5):
    ``Q(S, A) ← Q(S, A) + α [R + γ max_a Q(S', a) − Q(S, A)]``.

    Behaviour: ε-greedy in ``Q`` (``epsilon=1``: Géron's purely random exploration policy).

    With ``kappa`` set, Géron's exploration function ``f(Q, N) = Q + κ / (1 + N)``
    (Equation 18-6, ``N`` the times the action was taken in that state): actions are
    ε-greedy in ``f(Q(S, ·), N(S, ·))`` instead of ``Q``, and the target maximises
    ``f(Q(S', a'), N(S', a'))`` as the equation writes it,
    ``Q(S, A) ← Q(S, A) + α [R + γ max_a' f(Q(S', a'), N(S', a')) − Q(S, A)]``, so rarely
    tried actions look better than they are until tried.

    The ε floor is ours: Géron's behaviour is greedy in ``f`` (``epsilon=0`` here), which
    can leave an action untried forever. Untried, its ``f`` is ``0 + κ``: where a rival's
    ``f`` stays above that, greedy in ``f`` never tries it and its ``Q`` stays 0, however far
    from ``q*``; where ``κ`` is the largest ``f``, the whole bonus stays in every target
    that maximises over it, lifting the rival values that keep it untried. On
    RecyclingRobot with κ = 10 and ``epsilon=0`` an action stays untried (seeds 0–2) and
    ``Q`` ends 15–17 off ``q*`` (tested). With ``ε > 0`` throughout (``epsilon_final > 0``
    if ε decays), every available action of every state the runs keep visiting is tried
    infinitely often, every ``N → ∞``, the bonus in the targets fades as ``1/N``, and
    (with ``alpha_decay > 0``) ``Q`` converges to ``q*`` as Q-learning's does. It can be
    slow: under γ = 1 the bonuses in the targets add up around loops faster than the step
    costs drain them (RobotRoom, κ = 10, seed 0: max ``|Q − q*|`` 37 after 10^5 steps, 33
    after 10^6; with the default κ = 1, 0.3–0.5 after 10^5, seeds 0–2).
    """
    run = _Run(env, steps, rng, gamma, callback, eval_freq)
    sched = _Schedule(alpha, alpha_decay, epsilon, epsilon_final, epsilon_decay_steps)
    if kappa is not None:
        kappa = check_range("kappa", kappa, 0.0, math.inf)
    g = run.gamma
    Q = np.zeros((run.S, run.A))
    N = run.visits
    run.report(lambda: _learned(Q, None, None), force=True)
    while not run.done:
        s, available = run.reset()
        while True:
            f = Q[s] if kappa is None else Q[s] + kappa / (1.0 + N[s])
            a = run.epsilon_greedy(f, available, sched.eps(run.t))
            t, r, terminated, truncated, next_available = run.step(s, a)
            if terminated:
                target = r
            elif kappa is None:
                target = r + g * Q[t, next_available].max()
            else:
                target = r + g * (Q[t, next_available] + kappa / (1.0 + N[t, next_available])).max()
            Q[s, a] += sched.step_size(N[s, a] - 1) * (target - Q[s, a])
            run.report(lambda: _learned(Q, None, None))
            if terminated or truncated:
                break
            s, available = t, next_available
    run.report(lambda: _learned(Q, None, None), force=True)
    return run.result("q-learning" if kappa is None else "q-learning-f", Q=Q)


def afterstate_td(
    env: gym.Env,
    *,
    steps: int,
    rng: np.random.Generator,
    gamma: float | None = None,
    alpha: float = 0.5,
    alpha_decay: float = 0.1,
    epsilon: float = 0.1,
    epsilon_final: float | None = None,
    epsilon_decay_steps: int | None = None,
    initial_value: float = 0.5,
    callback: Callback | None = None,
    eval_freq: int | None = None,
) -> TabularResult:
    """The deck's tic-tac-toe learner (S&B 1.5, deck 003): a table of afterstate values.

    ``V(b)`` estimates the value of the position ``b`` right after our move, before the
    opponent replies (S&B 6.8's afterstates; ``env.unwrapped.afterstate(s, a)`` says which
    position a move makes). Moves are greedy in ``V(afterstate(s, a))``, except that with
    probability ``epsilon`` (10% in the deck) a move is uniformly random: exploratory. After
    every greedy move the previous afterstate is backed up towards the new one,
    ``V(b) ← V(b) + α [r + γ V(b') − V(b)]``, and at the end of the game the last one
    towards the final reward, ``V(b) ← V(b) + α [r − V(b)]``. An exploratory move causes
    no backup of the afterstate before it (S&B Figure 1.1: no arrow from e to c); its own
    afterstate is backed up by the next greedy move as usual.

    The deck starts from 1 for won positions, 0 for lost or drawn ones and 0.5 elsewhere,
    and has no rewards. Here every position starts at ``initial_value`` (0.5) and the env's
    reward (1 for a win, 0 otherwise: RLBasics/TicTacToe-v0's defaults) teaches the final
    positions their value on their first backup; the fixed point is the same: ``V(b)`` is
    the probability of winning after ``b`` when we play greedily from then on, and
    ``Q(s, a) = V(afterstate(s, a))`` is what the judge compares with ``q*``.

    The deck's step size is a constant α = 0.1 ("e.g."); S&B note that it must shrink for
    the values to converge. The defaults ``alpha=0.5, alpha_decay=0.1`` (α = 0.5 / (1 +
    0.1 n) after n backups of a position) are ours: against the random opponent they give
    the optimal winning probability 0.99479 after 10^5 steps (seed 0), where the deck's
    constant 0.1 gives 0.9896 (``alpha=0.1, alpha_decay=0``).
    """
    run = _Run(env, steps, rng, gamma, callback, eval_freq)
    sched = _Schedule(alpha, alpha_decay, epsilon, epsilon_final, epsilon_decay_steps)
    initial_value = check_range("initial_value", initial_value, -math.inf, math.inf)
    after = _afterstate_table(env.unwrapped, run.S, run.A)
    g = run.gamma
    V = np.full(int(after.max()) + 1, initial_value)
    updates = np.zeros(V.size, np.int64)

    def read() -> Learned:
        return Learned(Q=np.where(after >= 0, V[np.maximum(after, 0)], 0.0))

    def backup(b: int, target: float) -> None:
        V[b] += sched.step_size(updates[b]) * (target - V[b])
        updates[b] += 1

    run.report(read, force=True)
    while not run.done:
        s, available = run.reset()
        previous, reward = -1, 0.0  # our last afterstate, waiting for its backup
        while True:
            if run.rng.random() < sched.eps(run.t):
                a, greedy = run.random_action(available), False
            else:
                a, greedy = run.greedy(V[after[s]], available), True
            b = int(after[s, a])
            if b < 0:
                raise ValueError(f"env.unwrapped.afterstate({s}, {a}) is undefined for a move")
            if previous >= 0 and greedy:
                backup(previous, reward + g * V[b])
            t, reward, terminated, truncated, available = run.step(s, a)
            if terminated:
                backup(b, reward)
            previous = b
            run.report(read)
            if terminated or truncated:
                break
            s = t
    run.report(read, force=True)
    return run.result("afterstate-td", Q=read().Q)


def _afterstate_table(base: Any, S: int, A: int) -> NDArray[np.int64]:
    """``(S, A)``: a compact index of ``base.afterstate(s, a)`` for every legal move, −1
    where there is none (an occupied cell, a final position)."""
    if not callable(getattr(base, "afterstate", None)):
        raise TypeError(
            f"afterstate-td needs an env with afterstate(state, action) (e.g. "
            f"RLBasics/TicTacToe-v0); {type(base).__name__} has none"
        )
    codes = np.full((S, A), -1, np.int64)
    for s in range(S):
        for a in range(A):
            with contextlib.suppress(ValueError):  # no such move
                codes[s, a] = base.afterstate(s, a)
    found = codes >= 0
    if not found.any():
        raise ValueError("env.unwrapped.afterstate is undefined for every (state, action)")
    _, compact = np.unique(codes[found], return_inverse=True)
    out = np.full((S, A), -1, np.int64)
    out[found] = compact
    return out


def _mc_es(env: gym.Env, **kwargs: Any) -> TabularResult:
    return mc_control(env, exploring_starts=True, **kwargs)


def _every_visit_mc(env: gym.Env, **kwargs: Any) -> TabularResult:
    return mc_prediction(env, first_visit=False, **kwargs)


def _q_learning_f(env: gym.Env, *, kappa: float = 1.0, **kwargs: Any) -> TabularResult:
    return q_learning(env, kappa=kappa, **kwargs)


#: Learners by the name ``compare --algo`` takes (:data:`baselines.algos.TABULAR_NAMES`, in
#: that order: tests/test_layers.py holds the two equal).
LEARNERS: dict[str, Callable[..., TabularResult]] = {
    "mc": mc_prediction,
    "mc-every-visit": _every_visit_mc,
    "mc-es": _mc_es,
    "mc-control": mc_control,
    "td0": td0_prediction,
    "n-step-td": n_step_td,
    "sarsa": sarsa,
    "q-learning": q_learning,
    "q-learning-f": _q_learning_f,
    "afterstate-td": afterstate_td,
}
#: Learners that predict ``v_π`` of a given policy (the rest learn ``q*``).
PREDICTION = ("mc", "mc-every-visit", "td0", "n-step-td")


def learner_params(algo: str) -> set[str]:
    """The hyperparameters ``algo`` accepts (for validating a hyperparameter entry)."""
    fn = {"mc-es": mc_control, "mc-every-visit": mc_prediction, "q-learning-f": q_learning}.get(
        algo, LEARNERS[algo]
    )
    fixed = {"env", "steps", "rng", "gamma", "callback", "eval_freq", "_algo", "exploring_starts"}
    params = set(inspect.signature(fn).parameters) - fixed
    fixed_by_name = {"mc-every-visit": {"first_visit"}, "mc-es": {"epsilon"}}  # set by the name
    return params - fixed_by_name.get(algo, set())
