#!/usr/bin/env bash
# The test command: builds/reuses the venv, makes sure Redis and PostgreSQL answer on
# 127.0.0.1 (starting them when they are installed but stopped), then runs pytest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$(bash "$root/scripts/venv.sh")"
bash "$root/scripts/services.sh"
cd "$root"
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider "$@"
