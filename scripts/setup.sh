#!/usr/bin/env bash
# Create .venv and install RLBasics into it. Usage: bash scripts/setup.sh [EXTRAS]
#   EXTRAS: "" (the package alone) or "test" (SB3, torch, pytest, hypothesis, ruff).
# torch is pinned through constraints.txt to the CPU wheel (see that file).
set -euo pipefail
cd "$(dirname "$0")/.."
extras="${1:-}"
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade "pip>=24"
spec="."
[ -n "$extras" ] && spec=".[$extras]"
.venv/bin/python -m pip install --quiet -c constraints.txt -e "$spec"
