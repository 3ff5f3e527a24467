#!/usr/bin/env bash
# Set up (if needed) and run the main job: the exact solution of every lecture env.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
for env_id in $(.venv/bin/python -c "import rl_envs; print(' '.join(rl_envs.ENV_IDS))"); do
    .venv/bin/rlbasics solve "$env_id"
    echo
done
