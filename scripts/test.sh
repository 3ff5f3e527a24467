#!/usr/bin/env bash
# Set up (if needed) and run the whole test suite: lint, then pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh test
.venv/bin/ruff check rl_envs tests
.venv/bin/ruff format --check --quiet rl_envs tests
.venv/bin/python -m pytest "$@"
