"""``compare``: train a learner on an RLBasics env and hold what it learned against the truth.

    from baselines import compare
    result = compare("RLBasics/GridWorld-v0", algo="dqn", seed=0)
    print(result.report)
    result.metrics["policy_agreement"], result.metrics["normalized_score"]

Every number is exact: values of learned policies come from policy evaluation on the
env's model, never from rollouts.
"""

from __future__ import annotations

import importlib
import json
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

import rl_envs
from baselines.truth import Judgement, TabularTruth

#: Keys every ``--json`` result has (sweeps and acceptance checks read them).
REQUIRED_KEYS = (
    "env_id",
    "algo",
    "timesteps",
    "seed",
    "policy_agreement",
    "value_error_max",
    "value_error_mean",
    "policy_value_gap_max",
    "normalized_score",
    "wall_seconds",
)
#: Learners ``compare`` knows, by name.
ALGOS = ("dqn", "ppo", "a2c")


@dataclass
class Comparison:
    """One run: what was trained, and how far it ended from the exact truth.

    Attributes:
        env_id, algo, timesteps, seed: what ran.
        hyperparams: the rl-zoo3 entry used (after overrides).
        metrics: the final :class:`~baselines.truth.Judgement` metrics.
        curve: one metrics row per evaluation during training (``timesteps`` first).
        steps_to_optimal: the evaluated step from which the greedy policy stayed optimal to
            the end (None if it is not optimal at the end).
        first_optimal: the first evaluated step at which it was optimal.
        timesteps_trained: environment steps actually taken (PPO rounds the budget up to
            whole rollouts).
        wall_seconds: training and judging time.
        report: the text grids (exact vs learned).
        judgement: the final judgement, with its arrays.
    """

    env_id: str
    algo: str
    timesteps: int
    seed: int
    hyperparams: dict[str, Any]
    metrics: dict[str, Any]
    curve: list[dict[str, Any]]
    steps_to_optimal: int | None
    first_optimal: int | None
    timesteps_trained: int
    wall_seconds: float
    report: str
    judgement: Judgement = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the required keys at the top level, then everything else."""
        return {
            "env_id": self.env_id,
            "algo": self.algo,
            "timesteps": self.timesteps,
            "seed": self.seed,
            **self.metrics,
            "wall_seconds": self.wall_seconds,
            "steps_to_optimal": self.steps_to_optimal,
            "first_optimal": self.first_optimal,
            "timesteps_trained": self.timesteps_trained,
            "hyperparams": {k: _jsonable(v) for k, v in self.hyperparams.items()},
            "curve": self.curve,
        }

    def summary(self) -> str:
        m = self.metrics
        lines = [
            f"{self.env_id}  {self.algo}  {self.timesteps} steps  seed {self.seed}  "
            f"{self.wall_seconds:.1f} s",
            f"policy agreement      {m['policy_agreement']:.3f}"
            + (f"   wrong in states {m['wrong_states']}" if m["wrong_states"] else ""),
            f"normalised score      {m['normalized_score']:.4f}   (greedy policy, exact)",
        ]
        if "normalized_score_stochastic" in m:
            lines.append(
                f"                      {m['normalized_score_stochastic']:.4f}   "
                "(stochastic policy, exact)"
            )
        lines += [
            f"return                {m['return_greedy']:.4f}   optimal {m['return_optimal']:.4f}"
            f"   uniform random {m['return_uniform']:.4f}",
            f"policy value gap max  {m['policy_value_gap_max']:.4g}   (V* − V^greedy)",
            f"value error max/mean  {m['value_error_max']:.4g} / {m['value_error_mean']:.4g}"
            f"   (signed mean {m['value_error_signed_mean']:+.4g})",
        ]
        if "signed_q_error_mean" in m:
            lines.append(
                f"Q̂ − Q* on greedy     {m['signed_q_error_mean']:+.4g}   "
                f"(|Q̂ − Q*| max {m['q_error_max']:.4g})"
            )
        if m.get("improper_states"):
            lines.append(f"never terminates from {m['improper_states']} state(s)")
        if self.steps_to_optimal is not None:
            lines.append(f"optimal policy from step {self.steps_to_optimal} to the end")
        else:
            first = "never" if self.first_optimal is None else f"at step {self.first_optimal}"
            lines.append(f"not optimal at the end (first optimal: {first})")
        return "\n".join(lines)


def _jsonable(value: Any) -> Any:
    return value if isinstance(value, str | int | float | bool | list | dict | None) else str(value)


def truth_for(env: gym.Env) -> TabularTruth:
    """The exact truth of an env (one entry per kind of system)."""
    return TabularTruth.from_env(env)


# ---------------------------------------------------------------------------- files
def check_writable(out: str | Path) -> Path:
    """Create ``out`` and prove a file can be written there, before any training."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-test-"):
            pass
    except OSError as exc:
        raise OSError(f"--out {str(out)!r} is not a writable directory: {exc}") from None
    return out


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """``write(tmp)`` then rename over ``path``: readers never see a half-written file."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _save(result: Comparison, agent: Any, truth: TabularTruth, out: Path) -> None:
    from baselines import plots

    atomic_write(out / "model.zip", lambda p: agent.save(p))
    atomic_write(out / "report.txt", lambda p: p.write_text(result.report + "\n"))
    atomic_write(out / "values.png", lambda p: plots.values_figure(truth, result.judgement, p))
    atomic_write(out / "curve.png", lambda p: plots.curve_figure(result, p))
    text = json.dumps(result.to_dict(), indent=2)
    atomic_write(out / "result.json", lambda p: p.write_text(text + "\n"))  # last: complete


# ---------------------------------------------------------------------------- compare
def compare(
    env_id: str,
    *,
    algo: str = "dqn",
    timesteps: int | None = None,
    seed: int = 0,
    out: str | Path | None = None,
    hyperparams: str | Path | dict[str, Any] | None = None,
    eval_freq: int | None = None,
    progress_bar: bool = False,
    verbose: int = 0,
) -> Comparison:
    """Train ``algo`` on ``env_id`` and judge it against the env's exact solution.

    Args:
        env_id: a registered id with an exact model (``rlbasics envs``).
        algo: one of :data:`ALGOS`.
        timesteps: training budget; default the hyperparameter file's ``n_timesteps``.
        seed: seeds the agent and the environments.
        out: a directory for the SB3 zip, ``result.json``, ``report.txt``, ``values.png``,
            ``curve.png`` and SB3's ``progress.csv``; checked for writability first.
        hyperparams: an rl-zoo3 YAML file to read the entry from, a dict of overrides
            applied on top of the shipped entry, or ``"defaults"``: SB3's defaults (only γ
            set to the env's) with the shipped entry's budget.
        eval_freq: steps between exact evaluations (default: 1/50 of the budget).
        progress_bar: draw a tqdm bar on stderr.
        verbose: SB3's verbosity (1: its log table on stdout).
    """
    from baselines.sb3 import (
        GroundTruthCallback,
        ProgressCallback,
        load_hyperparams,
        make_agent,
        reward_scale,
    )

    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    if ":" in env_id:  # gymnasium's "module:Namespace/Id-v0": import the module, keep the id
        module, env_id = env_id.split(":", 1)
        importlib.import_module(module)
    if env_id not in gym.registry:
        raise ValueError(f"unknown env id {env_id!r}; known: {', '.join(rl_envs.ENV_IDS)}")
    if isinstance(hyperparams, dict):
        entry = {**load_hyperparams(algo, env_id), **hyperparams}
    elif hyperparams == "defaults":
        shipped = load_hyperparams(algo, env_id)
        entry = {"n_timesteps": shipped["n_timesteps"]} if "n_timesteps" in shipped else {}
    else:
        entry = load_hyperparams(algo, env_id, hyperparams)
    truth = truth_for(gym.make(env_id))
    budget = int(timesteps if timesteps is not None else entry.get("n_timesteps", 100_000))
    if budget < 1:
        raise ValueError(f"timesteps must be a positive integer, got {timesteps!r}")
    entry["n_timesteps"] = budget
    eval_freq = max(1, budget // 50) if eval_freq is None else eval_freq
    scale = reward_scale(entry)  # learned values are judged in the env's own units
    if out is not None:
        out = check_writable(out)
        # result.json is written last and marks a finished run: never leave a stale one
        (out / "result.json").unlink(missing_ok=True)

    start = time.perf_counter()
    agent = make_agent(
        algo,
        env_id,
        gamma=truth.gamma,
        seed=seed,
        hyperparams=entry,
        log_dir=out,
        verbose=verbose,
    )
    truth_cb = GroundTruthCallback(truth, eval_freq=eval_freq, value_scale=scale)
    callbacks = [truth_cb]
    if progress_bar:
        callbacks.append(ProgressCallback(budget, truth_cb))
    agent.learn(total_timesteps=budget, callback=callbacks)
    judgement = truth_cb.last
    wall = time.perf_counter() - start

    result = Comparison(
        env_id=env_id,
        algo=algo,
        timesteps=budget,
        seed=seed,
        hyperparams=entry,
        metrics=judgement.metrics,
        curve=truth_cb.history,
        steps_to_optimal=truth_cb.steps_to_optimal,
        first_optimal=truth_cb.first_optimal,
        timesteps_trained=int(agent.num_timesteps),
        wall_seconds=wall,
        report=truth.report(judgement),
        judgement=judgement,
    )
    if out is not None:
        _save(result, agent, truth, out)
    agent.get_env().close()
    return result
