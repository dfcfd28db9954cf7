"""`python -m services.reconstruction [celery worker options]`: the reconstruction worker."""

import sys

from services.worker import main

if __name__ == "__main__":
    main("reconstruction", sys.argv[1:])
