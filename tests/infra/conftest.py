"""tests/infra uses the service tests' fixtures (PostgreSQL schema, moto S3 endpoint)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "services"))

from fixtures import *  # noqa: E402,F401,F403
