#!/usr/bin/env bash
# Set up (if needed) and run the whole test suite: lint, then pytest, which deals whole test
# files out to worker processes (pytest-xdist: one per core, at most 4; a file's module
# fixtures are built once, on its worker). Extra arguments go to pytest (`-n 0`: one process).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh test
.venv/bin/ruff check rl_envs baselines tests benchmarks
.venv/bin/ruff format --check --quiet rl_envs baselines tests benchmarks
.venv/bin/python -m pytest -n auto --maxprocesses 4 --dist loadfile "$@"
