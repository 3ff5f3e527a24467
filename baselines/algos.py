"""The learners ``compare`` trains, by the names users type: one registry for every layer.

A leaf of :mod:`baselines` (it imports nothing), so that the report can order its rows and
the sweep check its files from one list. (Importing any ``baselines`` module still runs
``baselines/__init__``, which loads ``compare``'s path: gymnasium and the env layer, not
torch or SB3.) The
functions behind the names live with their learners: :data:`baselines.tabular.LEARNERS`
(keyed by :data:`TABULAR_NAMES`, in this order) and :data:`baselines.sb3.SB3_ALGOS`.
"""

from __future__ import annotations

__all__ = ["ALGOS", "SB3_NAMES", "TABULAR_NAMES"]

#: Stable-Baselines3 learners ``compare`` trains.
SB3_NAMES = ("dqn", "ppo", "a2c")
#: The lectures' tabular learners (decks 000–003; Sutton & Barto chapters 1, 5–7).
TABULAR_NAMES = (
    "mc",
    "mc-every-visit",
    "mc-es",
    "mc-control",
    "td0",
    "n-step-td",
    "sarsa",
    "q-learning",
    "q-learning-f",
    "afterstate-td",
)
#: Learners ``compare`` knows, by name: SB3's, then the lectures' tabular learners.
ALGOS = SB3_NAMES + TABULAR_NAMES
