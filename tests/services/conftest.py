"""The service tests' fixtures live in fixtures.py (shared with tests/infra)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from fixtures import *  # noqa: E402,F401,F403
from fixtures import new_key  # noqa: E402,F401
