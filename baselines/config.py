"""Shipped hyperparameters: one rl-zoo3-style YAML file per learner, keyed by env id.

``baselines/hyperparams/{dqn,ppo}.yml`` are rl-zoo3 files; the tabular learners' files
(``q-learning.yml``, ``sarsa.yml``, …) use the same layout, with the learner's keyword
arguments as keys. Reading them needs only PyYAML (no torch).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import yaml

#: rl-zoo3 keys this runner does not implement (rejected rather than silently ignored).
_UNSUPPORTED = {"normalize", "frame_stack", "callback", "vec_env_wrapper", "env_kwargs"}


def hyperparams_file(algo: str) -> Path:
    """The shipped file for ``algo``."""
    return Path(str(resources.files("baselines") / "hyperparams" / f"{algo}.yml"))


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The entry for ``env_id`` in ``path`` (default: the shipped file for ``algo``).

    An env without a shipped entry gets the learner's defaults (SB3's, or the tabular
    learner's keyword defaults), reported as ``{}``.
    """
    shipped = path is None
    if shipped:
        path = hyperparams_file(algo)
        if not path.is_file():  # no shipped file for this algo: the learner's defaults
            return {}
    as_dir = isinstance(path, str) and path.endswith(("/", "\\"))  # "DIR/": meant a folder
    path = Path(path)
    if as_dir and not path.exists():
        raise ValueError(
            f"hyperparameter directory {str(path)!r} does not exist (and a directory is not "
            f"a hyperparameter file: give a YAML file, e.g. {str(path / (algo + '.yml'))!r})"
        )
    if path.is_dir():
        raise ValueError(
            f"hyperparameter file {str(path)!r} is a directory; give a YAML file in it, "
            f"e.g. {str(path / (algo + '.yml'))!r}"
        )
    if not path.is_file():
        missing = next((p for p in reversed(path.parents) if not p.exists()), None)
        where = (
            f" (the directory {str(missing)!r} does not exist)"
            if missing is not None and missing != path
            else ""
        )
        raise ValueError(f"hyperparameter file {str(path)!r} does not exist{where}")
    try:
        table = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {exc}") from None
    except (UnicodeDecodeError, OSError) as exc:
        raise ValueError(f"{path}: cannot be read as a UTF-8 YAML file: {exc}") from None
    if not isinstance(table, dict):
        raise ValueError(f"{path}: expected a mapping of env ids to hyperparameters")
    if not shipped and env_id not in table:
        raise ValueError(f"{path} has no entry for {env_id!r}; it has {sorted(table)}")
    entry = table.get(env_id, {})
    if not isinstance(entry, dict):
        raise ValueError(f"{path}: the entry for {env_id!r} must be a mapping")
    unsupported = sorted(_UNSUPPORTED & set(entry))
    if unsupported:
        raise ValueError(f"{path}: {env_id}: keys {unsupported} are not supported here")
    return dict(entry)
