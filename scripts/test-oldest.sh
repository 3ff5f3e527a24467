#!/usr/bin/env bash
# The truth layer (rl_envs: envs, model, solvers) on the OLDEST gymnasium pyproject.toml allows.
# Builds .venv-oldest (the package alone, gymnasium==$OLDEST, pytest, pytest-xdist, hypothesis:
# no SB3, no torch) and runs the TESTS below in it, a file per worker as scripts/test.sh does.
# Usage: bash scripts/test-oldest.sh [PYTEST ARGS]
# tests/test_oldest_selection.py checks that TESTS is every test file importing nothing beyond
# the package's own dependencies, and that OLDEST is pyproject's lower bound for gymnasium.
set -euo pipefail
cd "$(dirname "$0")/.."

OLDEST=1.1.0

# Test files importing only the standard library, numpy, scipy, gymnasium, pytest, hypothesis,
# rl_envs and each other (sorted; tests/test_oldest_selection.py names a missing one).
TESTS=(
    tests/test_bandit_env.py
    tests/test_baselines_clash.py
    tests/test_cliff_room_deck001.py
    tests/test_envs.py
    tests/test_geron_fig18_7_18_8.py
    tests/test_gridworld_fig3_2_3_5.py
    tests/test_ids_in_other_processes.py
    tests/test_large_models.py
    tests/test_layers_env.py
    tests/test_model.py
    tests/test_model_faults.py
    tests/test_oldest_selection.py
    tests/test_recycling_robot_ex3_3.py
    tests/test_render_human.py
    tests/test_robot_room_aima_fig17.py
    tests/test_sampler.py
    tests/test_solvers.py
    tests/test_solvers_layout.py
    tests/test_sparse_model.py
    tests/test_toy_text_export.py
    tests/test_undiscounted.py
)

start=$SECONDS
[ -x .venv-oldest/bin/python ] || python3 -m venv .venv-oldest
.venv-oldest/bin/python -m pip install --quiet --upgrade "pip>=24"
.venv-oldest/bin/python -m pip install --quiet -c constraints.txt -e . \
    "gymnasium==$OLDEST" "pytest>=8" "pytest-xdist>=3.5" "hypothesis>=6.100"
.venv-oldest/bin/python -c "import gymnasium; print('.venv-oldest: gymnasium', gymnasium.__version__)"
echo ".venv-oldest ready in $((SECONDS - start)) s"

.venv-oldest/bin/python -m pytest -n auto --maxprocesses 4 --dist loadfile "${TESTS[@]}" "$@"
