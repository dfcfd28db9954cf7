"""The API test here uses the service tests' fixtures (tests/services/fixtures.py)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "services"))
