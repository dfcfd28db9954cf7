"""The web app's tests: the service fixtures (tests/services/fixtures.py), a live API server in a
thread for the browser tests, and scans fabricated through the API and the record steps."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent / "services"))
sys.path.insert(0, str(Path(__file__).parent))

from fixtures import *  # noqa: E402,F401,F403
from fixtures import new_key  # noqa: E402,F401
