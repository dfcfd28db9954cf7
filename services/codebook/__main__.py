"""`python -m services.codebook [celery worker options]`: the codebook worker."""

import sys

from services.worker import main

if __name__ == "__main__":
    main("codebook", sys.argv[1:])
