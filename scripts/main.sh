#!/usr/bin/env bash
# Set up (if needed) and run the main job: train DQN on Sutton & Barto's gridworld with the
# shipped hyperparameters and compare what it learned with the exact optimum.
# Extra arguments go to `rlbasics compare` (e.g. --out runs/gridworld --seed 1).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh baselines
.venv/bin/rlbasics compare RLBasics/GridWorld-v0 --algo dqn "$@"
