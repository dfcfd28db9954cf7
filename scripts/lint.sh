#!/usr/bin/env bash
# Lint and types, as CI runs them before the tests (.ci/run): ruff on the whole tree
# ([tool.ruff] in pyproject.toml), then mypy --strict on the modules listed below. The list
# only grows: a module joins it once it type-checks strictly, and stays clean after that.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$(bash "$root/scripts/venv.sh")"
cd "$root"
"$venv/bin/ruff" check .
STRICT=(
  shared/splatscan/errors.py
  shared/splatscan/int_sets.py
  shared/splatscan/progress.py
  shared/splatscan/threads.py
  shared/splatscan/schemas
)
"$venv/bin/mypy" --strict --ignore-missing-imports --follow-imports=silent --python-version 3.11 "${STRICT[@]}"
