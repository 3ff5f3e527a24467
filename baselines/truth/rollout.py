"""Judging a policy on an env with no exact model (CartPole): mean returns of seeded episodes.

No number here is exact: :class:`RolloutTruth` plays ``episodes`` evaluation episodes with
the learner's greedy policy and as many with its stochastic one, each episode reset with
its own seed, and reports the mean undiscounted return with its standard error (from the
independent episodes), against the most an episode can earn where that is known
(CartPole: one point a step, so the time limit: 500 for ``CartPole-v1``, 200 made with
``max_episode_steps=200``). The greedy policy is read as everywhere in this package: the
set of available actions at the learner's largest probability, exact ties included, one of
them drawn uniformly at each step (:func:`~baselines.truth.core.greedy_actions`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from baselines.truth.core import Judgement, RunSummary, greedy_actions, run_header, with_verdict

__all__ = ["EVAL_EPISODES", "Actor", "RolloutTruth", "return_max"]

#: Evaluation episodes per policy (greedy, stochastic).
EVAL_EPISODES = 100
#: Envs whose every step earns the same reward, by class: the most an episode earns is
#: that reward times the time limit.
_REWARD_PER_STEP = {"CartPoleEnv": 1.0}


class Actor(Protocol):
    """What is judged: action probabilities of a batch of observations (rows sum to 1)."""

    def probs(
        self, observations: Any, masks: NDArray[np.bool_] | None = None
    ) -> NDArray[np.float64]: ...


def return_max(env: gym.Env) -> float | None:
    """The most an episode of ``env`` can earn, where known (CartPole: its time limit)."""
    per_step = _REWARD_PER_STEP.get(type(env.unwrapped).__name__)
    limit = getattr(getattr(env, "spec", None), "max_episode_steps", None)
    return None if per_step is None or limit is None else per_step * limit


@dataclass(frozen=True)
class RolloutTruth:
    """Monte Carlo judging of an env without an exact model (module docstring).

    Attributes:
        env_id, env_kwargs: how every evaluation env is made.
        gamma: the discount the learner trained with (the returns judged are undiscounted).
        seed: seeds the episodes' resets and the actions drawn.
        episodes: evaluation episodes per policy.
    """

    kind: ClassVar[str] = "rollout"
    gamma_fixed: ClassVar[bool] = False

    env_id: str
    gamma: float
    seed: int = 0
    episodes: int = EVAL_EPISODES
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def n_states(self) -> int:
        return 0  # no table of states to read a learner out on

    def judge(self, actor: Actor) -> Judgement:
        """The greedy and the stochastic policy, ``episodes`` seeded episodes each."""
        env = gym.make(self.env_id, **self.env_kwargs)
        try:
            best = return_max(env)
            limit = getattr(env.spec, "max_episode_steps", None)
        finally:
            env.close()
        metrics: dict[str, Any] = {
            # the exact-truth keys every result has: no exact truth here
            "policy_agreement": None,
            "value_error_max": None,
            "value_error_mean": None,
            "policy_value_gap_max": None,
            "normalized_score": None,
            "return_max": best,
            "episode_steps_max": limit,
            "eval_episodes": self.episodes,
        }
        arrays: dict[str, NDArray] = {}
        for name, greedy, stream in (("greedy", True, 0), ("stochastic", False, 1)):
            returns = self.returns(actor, greedy=greedy, stream=stream)
            arrays[f"returns_{name}"] = returns
            metrics[f"return_{name}"] = float(returns.mean())
            metrics[f"return_{name}_se"] = float(returns.std(ddof=1) / np.sqrt(returns.size))
            metrics[f"full_episodes_{name}"] = (
                None if best is None else float(np.mean(returns >= best))
            )
        return with_verdict(self, Judgement(metrics=metrics, arrays=arrays))

    def returns(self, actor: Actor, *, greedy: bool, stream: int = 0) -> NDArray[np.float64]:
        """Undiscounted returns of ``episodes`` episodes, played side by side (one call of
        the actor per step for every episode still running). Episode ``i`` is reset with a
        seed drawn from ``SeedSequence([seed, stream])``; actions from a generator of
        ``SeedSequence([seed, stream, 1])``: the same seed, the same episodes."""
        seeds = np.random.default_rng(np.random.SeedSequence([self.seed, stream])).integers(
            2**31, size=self.episodes
        )
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, stream, 1]))
        envs = [gym.make(self.env_id, **self.env_kwargs) for _ in range(self.episodes)]
        try:
            obs = [e.reset(seed=int(s))[0] for e, s in zip(envs, seeds, strict=True)]
            totals = np.zeros(self.episodes)
            running = list(range(self.episodes))
            while running:
                masks = np.array([_mask(envs[i]) for i in running])
                p = actor.probs([obs[i] for i in running], masks)
                if greedy:
                    chosen = greedy_actions(p, masks | ~masks.any(axis=1, keepdims=True))
                    p = chosen / chosen.sum(axis=1, keepdims=True)
                u = rng.random(len(running))
                still = []
                for row, i in enumerate(running):
                    action = _draw(p[row], u[row])
                    obs[i], reward, terminated, truncated, _ = envs[i].step(action)
                    totals[i] += float(reward)
                    if not (terminated or truncated):
                        still.append(i)
                running = still
        finally:
            for e in envs:
                e.close()
        return totals

    def reached_optimum(self, judgement: Judgement) -> bool:
        """Every greedy evaluation episode earned the most an episode can (CartPole: it
        balanced the pole to the time limit); never where that most is unknown."""
        full = judgement.metrics.get("full_episodes_greedy")
        return full is not None and full == 1.0

    def report(self, judgement: Judgement) -> str:
        m = judgement.metrics
        best = "unknown" if m["return_max"] is None else f"{m['return_max']:g}"
        lines = [
            f"{m['eval_episodes']} seeded evaluation episodes per policy; most an episode "
            f"can earn: {best} (time limit {m['episode_steps_max']} steps)"
        ]
        for name in ("greedy", "stochastic"):
            full = m[f"full_episodes_{name}"]
            lines.append(
                f"  {name:<10} mean return {m[f'return_{name}']:8.2f} ± "
                f"{m[f'return_{name}_se']:.2f} (s.e.)"
                + ("" if full is None else f"   {full:.0%} of episodes at the maximum")
            )
        return "\n".join(lines)

    def figures(self) -> tuple[str, ...]:
        return ()

    @staticmethod
    def summarize(run: RunSummary) -> str:
        m = run.metrics
        best = "" if m["return_max"] is None else f" of at most {m['return_max']:g}"
        lines = [
            run_header(run),
            "no exact model: mean returns of seeded evaluation episodes (Monte Carlo; "
            "± one standard error)",
        ]
        for name in ("greedy", "stochastic"):
            full = m[f"full_episodes_{name}"]
            at_max = (
                "" if full is None else f"   ({full:.0%} of {m['eval_episodes']} at the maximum)"
            )
            lines.append(
                f"return ({name})".ljust(22)
                + f"{m[f'return_{name}']:.2f} ± {m[f'return_{name}_se']:.2f}{best}{at_max}"
            )
        return "\n".join(lines)


def _draw(p: NDArray[np.float64], u: float) -> int:
    """Inverse CDF: the action whose cumulative probability first exceeds ``u`` (an action
    of probability 0 is never drawn, even where the sum rounds below ``u``)."""
    a = int(np.searchsorted(np.cumsum(p), u, side="right"))
    return a if a < p.size and p[a] > 0 else int(np.flatnonzero(p > 0)[-1])


def _mask(env: gym.Env) -> NDArray[np.bool_]:
    masks = getattr(env.unwrapped, "action_masks", None)
    n = int(env.action_space.n)
    return np.asarray(masks(), bool).reshape(n) if callable(masks) else np.ones(n, bool)
