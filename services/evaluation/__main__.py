"""`python -m services.evaluation [celery worker options]`: the evaluation worker."""

import sys

from services.worker import main

if __name__ == "__main__":
    main("evaluation", sys.argv[1:])
