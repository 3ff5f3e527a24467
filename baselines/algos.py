"""The learners ``compare`` trains, by the names users type: one registry for every layer.

A leaf of :mod:`baselines` (it imports nothing), so that the report can order its rows and
the sweep check its files from one list. (Importing any ``baselines`` module still runs
``baselines/__init__``, which loads ``compare``'s path: gymnasium and the env layer, not
torch or SB3.) The
functions behind the names live with their learners: :data:`baselines.tabular.LEARNERS`
(keyed by :data:`TABULAR_NAMES`, in this order), :data:`baselines.sb3.SB3_ALGOS`,
:data:`baselines.sb3.CONTRIB_ALGOS` (sb3-contrib's, imported only when one is built) and
:func:`baselines.reinforce.train_reinforce` (:data:`TORCH_NAMES`).
"""

from __future__ import annotations

__all__ = ["ALGOS", "CONTRIB_NAMES", "MASKED_NAMES", "SB3_NAMES", "TABULAR_NAMES", "TORCH_NAMES"]

#: sb3-contrib's learners ``compare`` trains: MaskablePPO (rl-zoo3's ``ppo_mask``), PPO
#: that samples from, and is read out on, the available actions only; QR-DQN, judged like
#: DQN on the mean of its quantiles.
CONTRIB_NAMES = ("maskable-ppo", "qrdqn")
#: Learners that read the env's ``action_masks()`` (refused on envs without one).
MASKED_NAMES = ("maskable-ppo",)
#: Stable-Baselines3 learners ``compare`` trains (SB3's own, then sb3-contrib's).
SB3_NAMES = ("dqn", "ppo", "a2c", *CONTRIB_NAMES)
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
#: The package's own torch learners (:mod:`baselines.reinforce`: Géron's REINFORCE, deck
#: 002): any env with Discrete actions, judged exactly on a tabular env and by seeded
#: evaluation episodes on one without an exact model (CartPole).
TORCH_NAMES = ("reinforce",)
#: Learners ``compare`` knows, by name: SB3's, the lectures' tabular learners, then the
#: package's torch learners.
ALGOS = SB3_NAMES + TABULAR_NAMES + TORCH_NAMES
