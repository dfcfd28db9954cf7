"""Property-based tests (hypothesis) of the pure cores: inputs no bench has.

The ``ci`` profile (the default) is derandomized and keeps no example database, so a run is
the same on every machine and writes nothing into the checkout; each test sets its own
``max_examples`` so that the whole folder stays well under 3 minutes on 2 cores. For a longer
random search: ``SPLATSCAN_HYPOTHESIS=explore pytest tests/properties`` (examples found that
way are kept as ``@example``s or plain tests beside the property they broke)."""

import os

from hypothesis import HealthCheck, settings

settings.register_profile("ci", derandomize=True, database=None, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("explore", derandomize=False, database=None, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile(os.environ.get("SPLATSCAN_HYPOTHESIS", "ci"))

