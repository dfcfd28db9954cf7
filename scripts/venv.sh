#!/usr/bin/env bash
# Creates (or reuses) the project's virtual environment, installs the project into it and
# prints its path. It lives outside the checkout (~/.cache/splatscan/venv) so that fresh
# clones on the same machine (CI) reuse it; a fresh machine builds it once (about 5 minutes:
# torch 2.14.1 comes from this machine's local wheel cache).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${SPLATSCAN_VENV:-$HOME/.cache/splatscan/venv}"
py="${PYTHON:-python3.11}"
stamp="$(sha256sum "$root/pyproject.toml" | cut -c1-16)"
pipq() { "$venv/bin/python" -m pip install -q --disable-pip-version-check "$@" >&2; }
if [ ! -x "$venv/bin/python" ] || [ ! -f "$venv/.splatscan-stamp" ]; then
  echo "[venv] creating $venv (first run on this machine: a few minutes)" >&2
  rm -rf "$venv"
  mkdir -p "$(dirname "$venv")"
  "$py" -m venv "$venv"
  pipq --upgrade pip setuptools wheel
  pipq "torch==2.14.1" "torchvision==0.29.1"
  pipq -e "$root[dev]"
  echo "$stamp" > "$venv/.splatscan-stamp"
elif [ "$(cat "$venv/.splatscan-stamp")" != "$stamp" ]; then
  echo "[venv] pyproject.toml changed: updating $venv" >&2
  pipq -e "$root[dev]"
  echo "$stamp" > "$venv/.splatscan-stamp"
else
  # the checkout may have moved (a fresh clone): point the editable install at this one
  pipq --no-deps --no-build-isolation -e "$root"
fi
echo "$venv"
