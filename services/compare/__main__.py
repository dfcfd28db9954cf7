"""`python -m services.compare [celery worker options]`: the comparison worker."""

import sys

from services.worker import main

if __name__ == "__main__":
    main("compare", sys.argv[1:])
