"""`python -m services.ingestion [celery worker options]`: the ingestion worker."""

import sys

from services.worker import main

if __name__ == "__main__":
    main("ingestion", sys.argv[1:])
