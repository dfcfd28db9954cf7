#!/usr/bin/env bash
# The main job: an end-to-end run on the embedded default (no Docker, no servers).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$(bash "$root/scripts/venv.sh")"
exec "$venv/bin/splatscan" run --demo "$@"
