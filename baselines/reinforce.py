"""Géron's REINFORCE (deck 002, "Policy Gradients", "Keras Implementation"), with torch.

One top-to-bottom learner: play ``n_episodes_per_update`` episodes of at most ``n_max_steps``
steps with the current stochastic policy, discount each episode's rewards with γ and
normalise them over *all* the steps of the update (Géron's
``discount_and_normalize_rewards``: one mean and one standard deviation), then take one
optimiser step on the mean over every step of ``−Â · log π(a | s)``, for ``n_iterations``
updates. Géron weights each step's gradient of the binary cross-entropy
``−log π(a | s)`` by its normalised return and averages; the gradient of the mean weighted
loss is the same mean, computed here in one backward pass over the update's steps.

The policy (Géron's network, not printed in the deck; handson-ml3's notebook
``18_reinforcement_learning.ipynb``): one hidden layer of 5 units, then for two actions one
sigmoid output, the probability of action 0 ("left"); here the logits are ``[z, 0]``, so
``π(0 | s) = σ(z)`` exactly as his sigmoid. For ``Discrete(A)`` with A > 2 the output layer
has A logits and a softmax. The hidden activation is ReLU, as in handson-ml3 (the third
edition, whose text the deck follows: ``Nadam``); the second edition's notebook
(handson-ml2) used ``elu`` and ``Adam``. ``activation: elu`` selects that one.

Plumbing kept out of the way of the algorithm:

* Observations: a ``Discrete(n)`` observation (every RLBasics tabular env) is one-hot
  encoded; a ``Box`` observation is flattened as is (CartPole's four numbers).
* Available actions: an env with ``action_masks()`` (every RLBasics tabular env; only
  TicTacToe and ThreeStateMDP make some action unavailable) is sampled among its available
  actions only: the unavailable logits are −inf. A state with no available action keeps all.
* Initialisation: Keras' default (``init: keras``): Glorot-uniform weights, zero biases, for
  both layers. ``init: uniform`` zeroes the output layer instead, so that the untrained
  policy is exactly uniform over the available actions (the judge's "learner that did
  nothing"); the hidden layer is Glorot-uniform either way.
* Optimiser: ``torch.optim.NAdam(lr, betas=(0.9, 0.999), eps=1e-7, momentum_decay=1.0)``
  is Keras 3's (TensorFlow ≥ 2.11) ``Nadam``: Keras' momentum schedule is
  ``μ_t = β₁ (1 − ½ · 0.96^t)``, torch's ``β₁ (1 − ½ · 0.96^(ψ t))`` with
  ``ψ = momentum_decay`` (default 0.004, the schedule of Keras 2's legacy Nadam), and Keras'
  ε is 1e-7 (torch's default 1e-8). Both are set here to Keras 3's.
* An episode cut at ``n_max_steps`` (or by the env's own time limit) is a truncation; its
  returns are the discounted sums of the rewards seen, with nothing added for the steps
  after the cut: REINFORCE has no critic to bootstrap from. On a continuing env (the
  recycling robot) the last steps' returns are therefore short of their infinite-horizon
  value by up to γ^(steps left) of it.
* Where every return of an update is the same number (standard deviation 0: Géron's code
  divides by it and gets NaN), every advantage is 0.
* Randomness: the network's initial weights from a ``torch.Generator`` seeded by ``seed``;
  every action from a ``numpy.random.Generator`` seeded by ``seed``; the env reset with
  ``seed`` once, then left to run on (its own generator): one seed, one run.

References:
    Géron, *Hands-On Machine Learning*, 3rd ed., ch. 18, "Policy Gradients";
    lecture deck 002 (Marquette), "Keras Implementation"; Williams (1992).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray

from rl_envs.checks import check_choice, check_gamma, check_int, check_real

__all__ = [
    "ACTIVATIONS",
    "INITS",
    "Hyperparams",
    "ReinforcePolicy",
    "ReinforceRun",
    "check_action_space",
    "discount_and_normalize_rewards",
    "discount_rewards",
    "hyperparameter_names",
    "train_reinforce",
]

#: Hidden-layer activations: handson-ml3's (relu) and handson-ml2's (elu).
ACTIVATIONS = ("relu", "elu")
#: Initialisations: Keras' default (Glorot-uniform weights, zero biases), or the output
#: layer zeroed (the untrained policy exactly uniform).
INITS = ("keras", "uniform")


@dataclass(frozen=True)
class Hyperparams:
    """Géron's hyperparameters (his names), the deck's values as the defaults."""

    n_iterations: int = 150
    """Policy updates (Géron: 150)."""
    n_episodes_per_update: int = 10
    """Episodes played with the current policy before each update (Géron: 10)."""
    n_max_steps: int = 200
    """Steps after which a training episode is cut (Géron: 200)."""
    gamma: float = 0.95
    """Discount of the returns (Géron's ``discount_factor``: 0.95). On an env with an
    exact truth, the discount it is judged under (the env's own unless told otherwise)."""
    learning_rate: float = 0.01
    """Nadam's step size (Géron: 0.01)."""
    hidden_units: int = 5
    """Units of the one hidden layer (Géron: 5)."""
    activation: str = "relu"
    """Hidden activation: ``relu`` (handson-ml3) or ``elu`` (handson-ml2)."""
    init: str = "keras"
    """``keras``: Glorot-uniform weights and zero biases (Keras' default); ``uniform``: the
    output layer zeroed, so the untrained policy is uniform."""

    @classmethod
    def from_entry(cls, entry: dict[str, Any]) -> Hyperparams:
        """The hyperparameters of a ``compare`` entry (``n_timesteps`` is the budget, not
        one of them), every value checked; an unknown key is a ValueError naming the
        known ones."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(entry) - known - {"n_timesteps"})
        if unknown:
            raise ValueError(f"reinforce has no hyperparameter(s) {unknown}; it takes "
                             f"{sorted(known)}")  # fmt: skip
        values = {k: v for k, v in entry.items() if k in known}
        hp = cls(**values)
        check_int("n_iterations", hp.n_iterations, low=1)
        check_int("n_episodes_per_update", hp.n_episodes_per_update, low=1)
        check_int("n_max_steps", hp.n_max_steps, low=1)
        check_gamma(hp.gamma)
        check_real("learning_rate", hp.learning_rate, low=0.0, low_open=True)
        check_int("hidden_units", hp.hidden_units, low=1)
        check_choice("activation", hp.activation, ACTIVATIONS)
        check_choice("init", hp.init, INITS)
        return hp

    @property
    def max_steps(self) -> int:
        """The most environment steps a full run can take (every episode cut at the cap)."""
        return self.n_iterations * self.n_episodes_per_update * self.n_max_steps


def hyperparameter_names() -> set[str]:
    """The keys a ``reinforce`` entry takes (``n_timesteps``: the budget in steps)."""
    return {f.name for f in fields(Hyperparams)} | {"n_timesteps"}


def check_action_space(env: gym.Env) -> int:
    """The number of actions of ``env``, or a ValueError if they are not ``Discrete``; the
    observations must be ``Discrete`` (one-hot encoded) or a ``Box``."""
    space = env.action_space
    if not isinstance(space, gym.spaces.Discrete):
        raise ValueError(f"reinforce needs Discrete actions; got {space}")
    obs = env.observation_space
    if not isinstance(obs, gym.spaces.Discrete | gym.spaces.Box):
        raise ValueError(f"reinforce needs Discrete or Box observations; got {obs}")
    return int(space.n)


# ---------------------------------------------------------------------------- the returns
def discount_rewards(rewards: Sequence[float], gamma: float) -> NDArray[np.float64]:
    """Each step's discounted return ``G_t = r_t + γ G_{t+1}`` (Géron's ``discount_rewards``;
    his example: ``[10, 0, -50]`` with γ = 0.8 gives ``[-22, -40, -50]``)."""
    discounted = np.array(rewards, dtype=np.float64)
    for t in range(len(discounted) - 2, -1, -1):
        discounted[t] += gamma * discounted[t + 1]
    return discounted


def discount_and_normalize_rewards(
    all_rewards: Sequence[Sequence[float]], gamma: float
) -> list[NDArray[np.float64]]:
    """Every episode's discounted returns, normalised with one mean and one (population)
    standard deviation over all the steps of all the episodes (Géron's
    ``discount_and_normalize_rewards``); all advantages 0 where that deviation is 0."""
    discounted = [discount_rewards(r, gamma) for r in all_rewards]
    flat = np.concatenate(discounted) if discounted else np.zeros(0)
    mean, std = (flat.mean(), flat.std()) if flat.size else (0.0, 0.0)
    if std == 0.0:
        return [np.zeros_like(d) for d in discounted]
    return [(d - mean) / std for d in discounted]


# ---------------------------------------------------------------------------- the policy
class _Network(torch.nn.Module):
    """One hidden layer, then one logit (two actions: ``π(0|s) = σ(z)``) or A logits."""

    def __init__(self, n_inputs: int, n_actions: int, hp: Hyperparams, gen: torch.Generator):
        super().__init__()
        self.n_actions = n_actions
        self.hidden = torch.nn.Linear(n_inputs, hp.hidden_units, dtype=torch.float64)
        self.out = torch.nn.Linear(
            hp.hidden_units, 1 if n_actions == 2 else n_actions, dtype=torch.float64
        )
        self.activation = torch.nn.ReLU() if hp.activation == "relu" else torch.nn.ELU()
        with torch.no_grad():
            for layer in (self.hidden, self.out):
                torch.nn.init.xavier_uniform_(layer.weight, generator=gen)  # Keras' Glorot
                layer.bias.zero_()
            if hp.init == "uniform":
                self.out.weight.zero_()

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        z = self.out(self.activation(self.hidden(x)))
        if self.n_actions == 2:  # Géron's single sigmoid unit: p(left) = σ(z)
            return torch.cat([z, torch.zeros_like(z)], dim=1)
        return z


def _masked_log_probs(logits: torch.Tensor, masks: torch.Tensor) -> torch.Tensor:
    """log π over the available actions (a row with none available keeps every action)."""
    masks = masks | ~masks.any(dim=1, keepdim=True)
    return torch.log_softmax(logits.masked_fill(~masks, -torch.inf), dim=1)


@dataclass
class ReinforcePolicy:
    """The trained policy: the network and how observations reach it.

    :meth:`probs` gives ``π(· | s)`` for a batch of observations (and their action masks),
    as float64 rows that sum to 1 with exactly 0 on unavailable actions.
    """

    network: _Network
    observation_space: gym.Space
    n_actions: int

    def encode(self, observations: Sequence[Any] | NDArray) -> torch.Tensor:
        """A batch of observations as the network's input (one-hot for ``Discrete``)."""
        space = self.observation_space
        if isinstance(space, gym.spaces.Discrete):
            index = np.asarray(observations, dtype=np.int64).reshape(-1) - int(space.start)
            return torch.nn.functional.one_hot(torch.from_numpy(index), int(space.n)).double()
        flat = np.asarray(observations, dtype=np.float64).reshape(len(observations), -1)
        return torch.from_numpy(flat)

    def log_probs(self, observations: Sequence[Any], masks: NDArray[np.bool_]) -> torch.Tensor:
        masks = torch.from_numpy(np.array(masks, dtype=bool))  # a copy: torch may write it
        return _masked_log_probs(self.network.logits(self.encode(observations)), masks)

    def probs(
        self, observations: Sequence[Any] | NDArray, masks: NDArray[np.bool_] | None = None
    ) -> NDArray[np.float64]:
        """``(n, A)`` action probabilities of ``n`` observations (masks ``(n, A)`` bool or
        None: every action available)."""
        n = len(observations)
        if masks is None:
            masks = np.ones((n, self.n_actions), dtype=bool)
        with torch.no_grad():
            logp = self.log_probs(observations, np.asarray(masks, dtype=bool))
        p = logp.exp().numpy()
        return p / p.sum(axis=1, keepdims=True)


class _Snapshot:
    """The network's weights as NumPy arrays, for acting one step at a time (a torch call
    per step costs about 1 ms; this, a few µs). Same float64 arithmetic as the network:
    the probabilities agree with :meth:`ReinforcePolicy.probs` to rounding."""

    def __init__(self, policy: ReinforcePolicy) -> None:
        net = policy.network
        self.W1 = net.hidden.weight.detach().numpy().copy()
        self.b1 = net.hidden.bias.detach().numpy().copy()
        self.W2 = net.out.weight.detach().numpy().copy()
        self.b2 = net.out.bias.detach().numpy().copy()
        self.relu = isinstance(net.activation, torch.nn.ReLU)
        space = policy.observation_space
        self.discrete = isinstance(space, gym.spaces.Discrete)
        self.start = int(space.start) if self.discrete else 0
        self.two = policy.n_actions == 2

    def probs(self, obs: Any, mask: NDArray[np.bool_]) -> NDArray[np.float64]:
        if self.discrete:
            h = self.W1[:, int(obs) - self.start] + self.b1
        else:
            h = self.W1 @ np.asarray(obs, dtype=np.float64).reshape(-1) + self.b1
        h = np.maximum(h, 0.0) if self.relu else np.where(h > 0, h, np.expm1(np.minimum(h, 0)))
        z = self.W2 @ h + self.b2
        logits = np.array([z[0], 0.0]) if self.two else z
        if not mask.any():
            mask = np.ones_like(mask)
        logits = np.where(mask, logits, -np.inf)
        e = np.exp(logits - logits.max())
        return e / e.sum()


def _mask_of(env: gym.Env, n_actions: int) -> NDArray[np.bool_]:
    masks = getattr(env.unwrapped, "action_masks", None)
    if callable(masks):
        return np.asarray(masks(), dtype=bool).reshape(n_actions)
    return np.ones(n_actions, dtype=bool)


def sample(p: NDArray[np.float64], u: float) -> int:
    """The action whose cumulative probability first exceeds ``u`` in [0, 1) (inverse CDF:
    an action of probability 0 is never drawn)."""
    cdf = np.cumsum(p)
    a = int(np.searchsorted(cdf, u, side="right"))
    return a if a < p.size and p[a] > 0 else int(np.flatnonzero(p > 0)[-1])


# ---------------------------------------------------------------------------- training
@dataclass
class ReinforceRun:
    """What a training run did: the policy, the steps taken, and per update the mean
    (undiscounted) return and length of its episodes."""

    policy: ReinforcePolicy
    hyperparams: Hyperparams
    steps: int = 0
    iterations: int = 0
    curve: list[dict[str, float]] = field(default_factory=list)


#: ``callback(run)`` after every update (and once before the first, at step 0).
Callback = Callable[[ReinforceRun], None]


def train_reinforce(
    env: gym.Env,
    hp: Hyperparams,
    *,
    seed: int,
    budget: int | None = None,
    callback: Callback | None = None,
) -> ReinforceRun:
    """Géron's REINFORCE on ``env``: ``hp.n_iterations`` updates, or fewer if ``budget``
    environment steps are reached first (checked before each update: a run ends on a
    whole update). ``callback(run)`` runs before the first update and after each."""
    n_actions = check_action_space(env)
    space = env.observation_space
    n_inputs = int(space.n) if isinstance(space, gym.spaces.Discrete) else int(np.prod(space.shape))
    torch.set_num_threads(1)  # fastest for a 5-unit network on few cores (as SB3's runner)
    gen = torch.Generator().manual_seed(int(seed))
    network = _Network(n_inputs, n_actions, hp, gen)
    policy = ReinforcePolicy(network, space, n_actions)
    optimizer = torch.optim.NAdam(
        network.parameters(), lr=hp.learning_rate, eps=1e-7, momentum_decay=1.0
    )
    rng = np.random.default_rng(seed)
    run = ReinforceRun(policy, hp)
    if callback is not None:
        callback(run)
    first_reset = True
    for _ in range(hp.n_iterations):
        if budget is not None and run.steps >= budget:
            break
        # --- play: n episodes with the current stochastic policy
        observations, actions, masks, all_rewards = [], [], [], []
        acting = _Snapshot(policy)
        for _ in range(hp.n_episodes_per_update):
            obs, _ = env.reset(seed=int(seed) if first_reset else None)
            first_reset = False
            rewards = []
            for _ in range(hp.n_max_steps):
                mask = _mask_of(env, n_actions)
                p = acting.probs(obs, mask)
                action = sample(p, rng.random())
                observations.append(obs)
                actions.append(action)
                masks.append(mask)
                obs, reward, terminated, truncated, _ = env.step(action)
                rewards.append(float(reward))
                if terminated or truncated:
                    break  # the cap above is a truncation too: no bootstrap either way
            all_rewards.append(rewards)
        # --- learn: one step on mean(−Â · log π(a|s)) over every step of the update
        advantages = np.concatenate(discount_and_normalize_rewards(all_rewards, hp.gamma))
        logp = policy.log_probs(observations, np.array(masks))
        chosen = logp[torch.arange(len(actions)), torch.as_tensor(actions)]
        loss = -(torch.from_numpy(advantages) * chosen).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        # --- plumbing: the curve
        run.steps += len(actions)
        run.iterations += 1
        run.curve.append(
            {
                "timesteps": run.steps,
                "iteration": run.iterations,
                "return_train": float(np.mean([sum(r) for r in all_rewards])),
                "episode_length_train": float(np.mean([len(r) for r in all_rewards])),
            }
        )
        if callback is not None:
            callback(run)
    return run
