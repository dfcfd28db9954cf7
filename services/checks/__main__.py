"""`python -m services.checks [celery worker options]`: the checks worker."""

import sys

from services.worker import main

if __name__ == "__main__":
    main("checks", sys.argv[1:])
