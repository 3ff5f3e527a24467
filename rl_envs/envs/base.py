"""The thin environment every tabular model is sampled through."""

from __future__ import annotations

import bisect
import operator
import sys
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import InvalidAction
from numpy.typing import ArrayLike, NDArray

from rl_envs.checks import check_gamma, check_int, check_real
from rl_envs.envs.grid import GridLayout
from rl_envs.envs.sampling import ROW_LISTS_MAX as ROW_LISTS_MAX  # its old home, re-exported
from rl_envs.envs.sampling import SamplingTables
from rl_envs.model import TabularModel, check_finite


class TabularEnv(gym.Env[int, int]):
    """A gymnasium env whose ``reset`` and ``step`` sample a :class:`TabularModel`.

    Subclasses build the model (with a pure ``*_model`` function) and a :class:`GridLayout`
    for rendering and :meth:`to_grid` (or ``None`` and their own ``render``, when states
    are not cells of a room); this class does the sampling. ``step`` draws one
    uniform number from ``self.np_random`` and looks it up in the model's
    :class:`~rl_envs.envs.sampling.SamplingTables` (cumulative successor rows), so the
    dynamics the solvers read are exactly the dynamics sampled.

    Attributes:
        model: the exact :class:`TabularModel` (through wrappers: ``env.unwrapped.model``).
        gamma: the textbook discount of the task.
        layout: the :class:`GridLayout` of the picture, or ``None``.
        s: the current state.
        tables: what ``reset`` and ``step`` sample, ``SamplingTables.of(model)``.

    ``info`` holds ``prob``, the probability of the transition or start state just
    sampled, and, for models with state-dependent action sets, ``action_mask``: the actions
    available in the new state (a fresh array, as in Taxi).
    An action outside ``Discrete(A)`` raises :class:`gymnasium.error.InvalidAction`.
    An available-action mask is advice: an action outside it does what the model says.
    ``reset(options={"state": s})`` starts in the non-terminal state ``s`` instead of
    sampling ``model.initial`` (the exploring starts of Monte Carlo ES; ``info["prob"]``
    is then 1). ``options`` must be None or a dict whose keys are in :attr:`reset_options`.

    Render modes: ``"ansi"`` returns the text frame, ``"rgb_array"`` a picture, and
    ``"human"`` prints the text frame to stdout on every ``reset`` and ``step`` (no window,
    no pygame; ``render()`` prints it again and returns None).

    :attr:`P` is the model as gymnasium toy_text's read-only ``P[s][a]`` table (what
    bettermdptools' ``Planner(env.unwrapped.P)`` reads), and :attr:`initial_state_distrib`
    its start distribution, so :meth:`TabularModel.from_toy_text` reads these envs as well.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["ansi", "rgb_array", "human"],
        "render_fps": 4,
    }
    #: Textbook and lecture this env comes from (shown by ``rlbasics envs``).
    source: ClassVar[str] = ""
    #: One symbol per action, for policies printed as text.
    action_symbols: ClassVar[str] = ""
    #: Colours of cell characters in ``rgb_array`` frames.
    colors: ClassVar[dict[str, tuple[int, int, int]]] = {}
    #: The keys ``reset(options=...)`` takes (any other key is refused, not ignored).
    reset_options: ClassVar[tuple[str, ...]] = ("state",)

    def __init__(
        self,
        model: TabularModel,
        layout: GridLayout | None,
        *,
        gamma: float,
        render_mode: str | None = None,
    ) -> None:
        check_render_mode(render_mode, self.metadata)
        gamma = check_gamma(gamma)
        if layout is not None and layout.n_states != model.n_states:
            raise ValueError(f"layout has {layout.n_states} cells for {model.n_states} states")
        self.model = model
        self.layout = layout
        self.gamma = float(gamma)
        self.render_mode = render_mode
        self.observation_space = spaces.Discrete(model.n_states)
        self.action_space = spaces.Discrete(model.n_actions)
        self._n_actions = model.n_actions
        self._use(SamplingTables.of(model))
        self.s = int(np.flatnonzero(model.initial)[0])

    def _use(self, tables: SamplingTables) -> None:
        self._tables = tables
        self._rows: list | None = None  # the tables' Python-list rows, taken on the first step
        self._masked, self._masks = tables.masked, tables.action_mask  # read by every step

    @property
    def P(self) -> Mapping[int, Mapping[int, tuple[tuple[float, int, float, bool], ...]]]:
        """The model as gymnasium toy_text's table, ``P[s][a] = ((prob, next_state, reward,
        terminated), ...)``: :meth:`TabularModel.to_toy_text` (same entries, same order), read-only
        (mappings of tuples: assigning into it raises ``TypeError``).

        Built on first access and kept with the model, so every env of one model shares one
        table; a model whose table would pass
        :data:`~rl_envs.model.MAX_TOY_TEXT_BYTES` raises the ValueError of
        :meth:`~TabularModel.to_toy_text` (call ``model.to_toy_text(max_bytes=...)`` to build
        it anyway). Actions outside the action mask have their rows too: see
        :meth:`~TabularModel.to_toy_text`.
        """
        return self.model.derived("_toy_text_P", _read_only_table)

    @property
    def initial_state_distrib(self) -> NDArray[np.float64]:
        """The start distribution ``model.initial`` (read-only), under toy_text's name."""
        return self.model.initial

    @property
    def tables(self) -> SamplingTables:
        """What ``reset`` and ``step`` sample: ``SamplingTables.of(self.model)``, shared by
        every env (single or vector) of the same model."""
        return self._tables

    def __getstate__(self) -> dict[str, Any]:
        # the tables belong to the model: an unpickled env derives them from its own model
        state = self.__dict__.copy()
        for name in ("_tables", "_rows", "_terminal_list", "_masks"):
            state.pop(name, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._use(SamplingTables.of(self.model))

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        start = self.start_state(options)
        if start is not None:  # exploring starts (Monte Carlo ES) begin anywhere
            self.s = start
            prob = 1.0
        else:
            tables = self._tables
            i = int(np.searchsorted(tables.init_cdf, self.np_random.random(), side="right"))
            self.s = int(tables.init_states[i])
            prob = float(self.model.initial[self.s])
        if self.render_mode == "human":
            self.render()
        return self.s, self._info(prob)

    def start_state(self, options: dict[str, Any] | None) -> int | None:
        """The state ``reset(options=...)`` asks for (validated), or None to sample one."""
        options = check_options(options, self.reset_options)
        start = options.get("state")
        return None if start is None else check_state(start, self.model)

    def _info(self, prob: float) -> dict[str, Any]:
        if self._masked:
            return {"prob": prob, "action_mask": self._masks[self.s].copy()}
        return {"prob": prob}

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        a = check_action(action, self._n_actions)
        s = self.s
        u = self.np_random.random()
        if self._rows is None and self._tables.fits_row_lists:
            self._rows, self._terminal_list = self._tables.row_lists
        if self._rows is not None:  # Python lists: a scalar lookup costs no numpy call
            cdf, nxt, rew, prob = self._rows[s * self._n_actions + a]
            k = bisect.bisect_right(cdf, u) if len(cdf) > 1 else 0
            t, r, p = nxt[k], rew[k], prob[k]
            terminated = self._terminal_list[t]
        else:
            tb = self._tables
            k = int(np.searchsorted(tb.cdf[s, a], u, side="right"))
            t, r, p = int(tb.next_state[s, a, k]), float(tb.reward[s, a, k]), tb.prob[s, a, k]
            terminated = bool(tb.terminal[t])
        self.s = t
        if self.render_mode == "human":
            self.render()
        return t, r, terminated, False, self._info(float(p))

    def render(self) -> str | NDArray[np.uint8] | None:
        """The current frame: text (``"ansi"``), a picture (``"rgb_array"``), or the text
        printed to stdout and None (``"human"``)."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='ansi', "
                "'rgb_array' or 'human' to gymnasium.make."
            )
            return None
        if self.render_mode == "ansi":
            return self.ansi_frame()
        if self.render_mode == "human":
            return show(self.ansi_frame())
        return self.rgb_frame()

    def ansi_frame(self) -> str:
        """The text frame of the current state (what ``"ansi"`` returns and ``"human"``
        prints), whatever the render mode."""
        if self.layout is None:
            raise NotImplementedError(f"{type(self).__name__} must implement ansi_frame()")
        return self.layout.render_ansi(self.s)

    def rgb_frame(self) -> NDArray[np.uint8]:
        """The ``rgb_array`` picture of the current state, whatever the render mode."""
        if self.layout is None:
            raise NotImplementedError(f"{type(self).__name__} must implement rgb_frame()")
        return self.layout.render_rgb(self.s, self.colors)

    # ------------------------------------------------------------------ extras
    def action_masks(self) -> NDArray[np.bool_]:
        """Available actions in the current state (sb3-contrib's MaskablePPO reads this)."""
        return self._masks[self.s].copy()

    def to_grid(self, values: ArrayLike) -> NDArray[np.float64]:
        """Per-state ``values`` as a 2-D array in picture order (row 0 on top), NaN on walls."""
        if self.layout is None:
            raise TypeError(f"{type(self).__name__}'s states are not cells of a grid")
        return self.layout.to_grid(values)


def show(frame: str) -> None:
    """Print a text frame to stdout (the ``"human"`` render mode), flushed at once."""
    sys.stdout.write(frame if frame.endswith("\n") else frame + "\n")
    sys.stdout.flush()


def _read_only_table(
    model: TabularModel,
) -> Mapping[int, Mapping[int, tuple[tuple[float, int, float, bool], ...]]]:
    """``model.to_toy_text()`` as mappings of tuples that cannot be changed (each row list is
    turned into a tuple in place, so the build holds one table, not two)."""
    table: dict[int, Any] = model.to_toy_text()
    for s, row in table.items():
        for a, outcomes in row.items():
            row[a] = tuple(outcomes)
        table[s] = MappingProxyType(row)
    return MappingProxyType(table)


def check_render_mode(render_mode: str | None, metadata: dict[str, Any]) -> None:
    """Refuse a render mode the env does not list in ``metadata["render_modes"]``."""
    if render_mode is not None and render_mode not in metadata["render_modes"]:
        raise ValueError(
            f"render_mode must be one of {metadata['render_modes']} or None, got {render_mode!r}"
        )


def check_action(action: Any, n: int) -> int:
    """``action`` as an int in ``0..n-1`` (ints, numpy integers, 0-d integer arrays), or
    gymnasium's :class:`~gymnasium.error.InvalidAction` naming the allowed range."""
    try:
        a = operator.index(action)
    except TypeError:
        raise InvalidAction(f"action must be an integer in 0..{n - 1}, got {action!r}") from None
    if not 0 <= a < n:
        raise InvalidAction(f"action must be in 0..{n - 1}, got {a}")
    return a


def check_options(options: Any, allowed: tuple[str, ...]) -> dict[str, Any]:
    """``reset``'s ``options``: None (as ``{}``) or a dict whose keys are all in ``allowed``;
    anything else is a ValueError naming the allowed keys."""
    if options is None:
        return {}
    takes = f"the key(s) {', '.join(repr(k) for k in allowed)}" if allowed else "no keys"
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be None or a dict with {takes}, got {options!r}")
    unknown = [k for k in options if k not in allowed]
    if unknown:
        raise ValueError(f"options has unknown key(s) {unknown}; it takes {takes}")
    return dict(options)


def check_state(state: Any, model: TabularModel) -> int:
    """``state`` as a non-terminal state index of ``model``, or a ValueError naming it."""
    try:
        s = check_int("options['state']", state)
    except ValueError:  # a float, a string, a bool: not a state index
        raise ValueError(f"options['state'] must be an integer state, got {state!r}") from None
    if not 0 <= s < model.n_states or model.terminal[s]:
        live = model.n_states - int(model.terminal.sum())
        raise ValueError(
            f"options['state'] must be a non-terminal state in 0..{model.n_states - 1} "
            f"({live} non-terminal), got {state!r}"
        )
    return int(s)


#: Validate a reward constructor argument (a finite number), naming it in the error.
check_reward = check_finite


def check_range(
    name: str, value: float, low: float, high: float, *, open_low: bool = False
) -> float:
    """Validate a finite number in [low, high] (``open_low``: in (low, high]), naming it
    in the error (:func:`rl_envs.checks.check_real`)."""
    return check_real(name, value, low=low, high=high, low_open=open_low)
