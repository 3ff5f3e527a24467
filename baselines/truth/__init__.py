"""Exact truth for judging learners: what an agent learned, held against the exact solution.

A *truth* knows a system's exact optimum and turns whatever a learner exposes into a
:class:`Judgement`: a flat dict of metrics (the keys ``rlbasics compare --json`` prints)
plus the arrays behind them. One class per kind of system owns everything kind-specific
(judging, the verdict, the text, which figures), so :func:`compare
<baselines.compare.compare>` judges, summarises and draws through the :class:`Truth`
interface alone:

==================  =========================================================================
``core``            the protocol, the greedy set (exact ties), the normalised score, curves
``tabular``         :class:`TabularTruth`: policy evaluation on the env's model (no Monte
                    Carlo noise in any number), gymnasium toy_text envs included
``bandit``          :class:`BanditTaskTruth`: one task's q*; several tasks aggregated
``lq``              :class:`LQTruth`: the Riccati optimum and a learned control law
``rollout``         :class:`RolloutTruth`: no exact model (CartPole): mean returns of
                    seeded evaluation episodes, with standard errors
``select``          :func:`kind_of` (the one place the kind is decided), :func:`truth_for`,
                    and :func:`judge` for your own learner's tables
==================  =========================================================================
"""

from __future__ import annotations

from baselines.truth.bandit import BanditTaskTruth, aggregate, mean_curve, testbed_table
from baselines.truth.core import (
    JUDGE,
    Judgement,
    Learned,
    RunSummary,
    Truth,
    agreement,
    curve_row,
    first_optimal,
    greedy_actions,
    normalized_score,
    optimal_since,
    uniform_over,
)
from baselines.truth.lq import LearnedControl, LQTruth
from baselines.truth.rollout import RolloutTruth, return_max
from baselines.truth.select import TRUTHS, judge, kind_of, truth_for
from baselines.truth.tabular import TabularTruth, is_toy_text

__all__ = [
    "JUDGE",
    "TRUTHS",
    "BanditTaskTruth",
    "Judgement",
    "LQTruth",
    "Learned",
    "LearnedControl",
    "RolloutTruth",
    "RunSummary",
    "TabularTruth",
    "Truth",
    "aggregate",
    "agreement",
    "curve_row",
    "first_optimal",
    "greedy_actions",
    "is_toy_text",
    "judge",
    "kind_of",
    "mean_curve",
    "normalized_score",
    "optimal_since",
    "return_max",
    "testbed_table",
    "truth_for",
    "uniform_over",
]
