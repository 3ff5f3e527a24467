"""rl-zoo3's scripts on the RLBasics ids: ``python -m rl_envs.zoo SCRIPT [ARGS...]``.

``python -m rl_zoo3.train --env RLBasics/GridWorld-v0`` fails (``ValueError: ... not found
in gym registry``; ``enjoy`` and ``record_video``: ``KeyError: 'RLBasics/GridWorld-v0'``)
unless something imports :mod:`rl_envs` first (``train`` and ``enjoy`` have
``--gym-packages rl_envs`` for that; ``record_video`` and ``record_training`` have no such
flag). This module registers the ``RLBasics/`` ids, then runs ``rl_zoo3.SCRIPT`` in the same
process, as ``python -m rl_zoo3.SCRIPT ARGS`` would (:func:`runpy.run_module` with
``run_name="__main__"`` and ``sys.argv`` set), so rl-zoo3's scripts work on them::

    python -m rl_envs.zoo train --algo dqn --env RLBasics/GridWorld-v0 -f logs \\
        -conf "$(rlbasics hyperparams --path dqn)"
    python -m rl_envs.zoo enjoy --algo dqn --env RLBasics/GridWorld-v0 -f logs --no-render

SCRIPT is a module of rl_zoo3 that runs as a script (its source has
``if __name__ == "__main__":``), named as after ``python -m rl_zoo3.``: ``train``,
``enjoy``, ``record_video``, ``plots.plot_train``, ...; a module's last part alone
(``plot_train``) names it too when no other script shares it. ``--help`` lists the scripts of
the rl_zoo3 installed.

Subprocesses see the ids too. rl-zoo3's vector envs (``--vec-env subproc``) pickle the
env's :class:`gymnasium.envs.registration.EnvSpec`, whose entry point
(``rl_envs.envs....:...Env``) imports :mod:`rl_envs` in the child. ``record_training`` runs
``python -m rl_zoo3.record_video`` in a fresh interpreter found on ``PATH``: while a script
runs, :func:`subprocess.call` turns such a command into ``sys.executable -m rl_envs.zoo
record_video ...`` (this interpreter, the ids registered); every other command is left as
it is. ``record_training`` also runs an ``ffmpeg`` program from ``PATH``: without one it is
refused before it starts (rl-zoo3 would record every video, then fail).

Importing this module imports neither rl_zoo3 nor torch: rl_zoo3 is found (not imported)
to list its scripts, and loads when a script runs. Without it, the error says
``pip install 'rlbasics[zoo]'``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import re
import runpy
import shutil
import subprocess
import sys
from collections.abc import Iterator, Sequence
from importlib.metadata import PackageNotFoundError, requires, version
from pathlib import Path
from typing import Any

from rl_envs.registration import register_envs

__all__ = ["INSTALL", "main", "resolve", "scripts"]

#: How to get rl_zoo3 (and what its scripts import) with RLBasics.
INSTALL = "pip install 'rlbasics[zoo]'"

PROG = "python -m rl_envs.zoo"

_MAIN_GUARD = re.compile(r"""^if __name__ == ["']__main__["']\s*:""", re.M)


def _refusal(message: str) -> SystemExit:
    """A refusal: one line on stderr, ``python -m rl_envs.zoo: MESSAGE``, exit status 1."""
    return SystemExit(f"{PROG}: {message}")


def _rl_zoo3_folder() -> Path | None:
    """The installed rl_zoo3 package's folder, found without importing it; None if absent."""
    try:
        spec = importlib.util.find_spec("rl_zoo3")
    except (ImportError, ValueError):  # a broken entry in sys.modules
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations)))


def scripts() -> tuple[str, ...]:
    """rl-zoo3's scripts, sorted: each module of the installed rl_zoo3 whose source has
    ``if __name__ == "__main__":``, named after ``rl_zoo3.`` (``"train"``,
    ``"plots.plot_train"``). Raises :class:`SystemExit` (saying to install the ``zoo``
    extra) if rl_zoo3 is not installed."""
    folder = _rl_zoo3_folder()
    if folder is None:
        raise _refusal(f"rl_zoo3 is not installed: {INSTALL}")
    found = []
    for path in folder.rglob("*.py"):
        parts = path.relative_to(folder).with_suffix("").parts
        if parts[-1] == "__init__":
            continue
        if _MAIN_GUARD.search(path.read_text(encoding="utf-8", errors="replace")):
            found.append(".".join(parts))
    return tuple(sorted(found))


def resolve(script: str, known: Sequence[str]) -> str:
    """The module ``rl_zoo3.<name>`` that ``script`` names among ``known`` (see
    :func:`scripts`): its full name after ``rl_zoo3.`` (a leading ``rl_zoo3.`` is
    accepted), or its last part if no other script has that last part. Raises
    :class:`SystemExit` naming the valid scripts otherwise."""
    name = script.removeprefix("rl_zoo3.")
    if name in known:
        return f"rl_zoo3.{name}"
    short = [k for k in known if k.rpartition(".")[2] == name]
    if len(short) == 1:
        return f"rl_zoo3.{short[0]}"
    raise _refusal(
        f"unknown script {script!r}; rl_zoo3 {_version()} has: {', '.join(known)}"
        + (f" ({' or '.join(short)}?)" if short else "")
    )


def _version() -> str:
    try:
        return version("rl_zoo3")
    except PackageNotFoundError:
        return "(version unknown)"


def _usage(known: Sequence[str]) -> str:
    return (
        f"usage: {PROG} SCRIPT [ARGS...]\n\n"
        "Register the RLBasics/ ids, then run rl-zoo3's SCRIPT with ARGS, as\n"
        "`python -m rl_zoo3.SCRIPT ARGS` would (`SCRIPT --help`: the script's options).\n\n"
        f"scripts of rl_zoo3 {_version()}: {', '.join(known)}\n\n"
        "example:\n"
        f"  {PROG} train --algo dqn --env RLBasics/GridWorld-v0 -f logs \\\n"
        '      -conf "$(rlbasics hyperparams --path dqn)"\n'
        f"  {PROG} enjoy --algo dqn --env RLBasics/GridWorld-v0 -f logs --no-render"
    )


def _zoo_command(args: Any) -> list[str] | None:
    """``[sys.executable, "-m", "rl_envs.zoo", SCRIPT, ...]`` for a command
    ``["python", "-m", "rl_zoo3.SCRIPT", ...]`` (any interpreter named python*); else None."""
    if isinstance(args, (str, bytes)) or not isinstance(args, Sequence) or len(args) < 3:
        return None
    first, flag, module = (str(a) for a in args[:3])
    if not Path(first).name.startswith("python") or flag != "-m":
        return None
    if not module.startswith("rl_zoo3."):
        return None
    return [sys.executable, "-m", "rl_envs.zoo", module.removeprefix("rl_zoo3."), *args[3:]]


@contextlib.contextmanager
def _children_see_the_ids() -> Iterator[None]:
    """While the block runs, ``subprocess.call(["python", "-m", "rl_zoo3.X", ...])`` (how
    ``record_training`` runs ``record_video``) runs ``rl_envs.zoo X`` in this interpreter."""
    original = subprocess.call

    def call(args: Any, *rest: Any, **kwargs: Any) -> int:
        command = _zoo_command(args)
        return original(args if command is None else command, *rest, **kwargs)

    subprocess.call = call
    try:
        yield
    finally:
        subprocess.call = original


def _missing_module_hint(name: str) -> str:
    """How to install ``name``: the extra of rl_zoo3 that declares it, if any."""
    top = name.partition(".")[0]
    try:
        declared = requires("rl_zoo3") or []
    except PackageNotFoundError:
        declared = []
    for requirement in declared:
        match = re.match(r"([A-Za-z0-9_.-]+).*extra\s*==\s*['\"]([\w-]+)['\"]", requirement)
        if match and match.group(1).lower().replace("-", "_") == top.lower():
            extra = match.group(2)
            return f"rl-zoo3 declares it in its {extra} extra: pip install 'rl_zoo3[{extra}]'"
    if top == "rl_zoo3":
        return INSTALL
    return f"pip install {top}"


def _check_ffmpeg() -> None:
    """record_training captions and joins its videos with an ``ffmpeg`` program from
    ``PATH``; without one it records every video, then fails on a file ffmpeg did not
    write (``FileNotFoundError``). Refuse before that."""
    if shutil.which("ffmpeg") is None:
        raise _refusal(
            "record_training runs an `ffmpeg` program, and there is none on PATH: "
            'apt-get install ffmpeg, or link the one imageio-ffmpeg ships: ln -s "$(python '
            "-c 'import imageio_ffmpeg; print(imageio_ffmpeg.get_ffmpeg_exe())')\" "
            "~/.local/bin/ffmpeg"
        )


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``python -m rl_envs.zoo SCRIPT ARGS...`` with ``argv`` (default:
    ``sys.argv[1:]``): register the ids, then run ``rl_zoo3.SCRIPT`` as ``__main__`` with
    ``sys.argv`` = ``[its file, *ARGS]``; return 0 when the script returns (a script that
    calls ``sys.exit`` exits with its own status)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        try:
            known = scripts()
        except SystemExit:
            if argv:  # --help without rl_zoo3: say so, and how to get it
                raise
            known = ()
        print(_usage(known), file=sys.stdout if argv else sys.stderr)
        return 0 if argv else 2  # no SCRIPT: the usage, as an error
    module = resolve(argv[0], scripts())
    if module == "rl_zoo3.record_training" and not {"-h", "--help"} & set(argv):
        _check_ffmpeg()
    register_envs()
    saved = sys.argv
    sys.argv = [module, *argv[1:]]  # runpy puts the module's file in sys.argv[0]
    try:
        with _children_see_the_ids():
            runpy.run_module(module, run_name="__main__", alter_sys=True)
    except ModuleNotFoundError as exc:
        if exc.name is None or importlib.util.find_spec(exc.name.partition(".")[0]) is not None:
            raise  # not a missing package: a bug to show in full
        raise _refusal(
            f"{module} needs {exc.name}, which is not installed ({_missing_module_hint(exc.name)})"
        ) from None
    finally:
        sys.argv = saved
    return 0


if __name__ == "__main__":
    sys.exit(main())
