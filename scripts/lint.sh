#!/usr/bin/env bash
# Lint and types, as CI runs them before the tests (.ci/run): ruff on the whole tree
# ([tool.ruff] in pyproject.toml), mypy on the whole library, then mypy --strict on the
# packages and modules listed below. The list only grows: a package joins it once it
# type-checks strictly, and stays clean after that.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$(bash "$root/scripts/venv.sh")"
cd "$root"
"$venv/bin/ruff" check .
MYPY=("$venv/bin/mypy" --ignore-missing-imports --follow-imports=silent --python-version 3.11)
"${MYPY[@]}" shared/splatscan
STRICT=(
  shared/splatscan/scene
  shared/splatscan/codebook
  shared/splatscan/register
  shared/splatscan/compare
  shared/splatscan/corrections
  shared/splatscan/errors.py
  shared/splatscan/int_sets.py
  shared/splatscan/progress.py
  shared/splatscan/threads.py
  shared/splatscan/schemas
)
"${MYPY[@]}" --strict "${STRICT[@]}"
