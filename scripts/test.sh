#!/usr/bin/env bash
# Set up (if needed) and run the whole test suite: lint, then pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh test
.venv/bin/ruff check rl_envs baselines tests benchmarks
.venv/bin/ruff format --check --quiet rl_envs baselines tests benchmarks
.venv/bin/python -m pytest "$@"
