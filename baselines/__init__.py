"""Learners judged against the exact truth of the RLBasics environments.

``compare`` trains a learner and reports, exactly, how far what it learned is from the
optimum; ``judge`` does the same for a table you learned yourself; ``GroundTruthCallback``
logs the same during SB3 training. Importing this package
imports Stable-Baselines3 and torch only when those names are first used.

Layers, lowest first (a module imports only from its own layer or below; ``rl_envs`` is
below them all and never imports this package — tests/test_layers.py holds both):

1. leaves: ``files`` (the atomic, durable writer; JSON), ``algos`` (the learner registry),
   ``values`` (SB3 hyperparameter checks), ``config`` (the shipped hyperparameters),
   ``wrappers`` (the reward-scale wrapper);
2. ``truth``: one truth per kind of system (tabular, bandit, LQ) and ``judge``;
3. learners: ``tabular``, ``bandits``, ``lq``, ``sb3`` (runner and read-out), ``vec``;
4. compare's one path: ``plan`` (checks), ``training`` (the trainers, one result builder),
   ``comparison`` (the result);
5. ``plots``: figures of what it is given; then ``compare`` (writes them);
6. ``geron``, ``sweep`` (spec, store, backends), ``report`` (statistics); ``cli``.
"""

from __future__ import annotations

import warnings
from importlib import metadata
from pathlib import Path
from typing import Any


def _other_baselines() -> str | None:
    """Where another installed distribution named ``baselines`` (OpenAI's) lives, or None.
    Both are the top-level package ``baselines``: whichever comes first on ``sys.path`` is
    imported and the other is hidden."""
    try:
        other = metadata.distribution("baselines")
    except metadata.PackageNotFoundError:
        return None
    return f"baselines {other.version} at {other.locate_file('')}"


_other = _other_baselines()
if _other is not None:
    warnings.warn(
        f"another package named 'baselines' is installed ({_other}); 'import baselines' "
        f"gets RLBasics' learners from {Path(__file__).parent} in this process and hides it. "
        "Use separate virtualenvs, or `pip uninstall baselines` if you do not need it",
        UserWarning,
        stacklevel=2,
    )

from baselines.compare import ALGOS, REQUIRED_KEYS, Comparison, compare  # noqa: E402
from baselines.truth import Judgement, Learned, TabularTruth, greedy_actions, judge  # noqa: E402

__all__ = [
    "ALGOS",
    "REQUIRED_KEYS",
    "Comparison",
    "GroundTruthCallback",
    "Judgement",
    "Learned",
    "TabularTruth",
    "compare",
    "greedy_actions",
    "judge",
]


def __getattr__(name: str) -> Any:
    if name == "GroundTruthCallback":
        from baselines.sb3 import GroundTruthCallback

        return GroundTruthCallback
    raise AttributeError(f"module 'baselines' has no attribute {name!r}")
