"""`python -m services.register [celery worker options]`: the register worker."""

import sys

from services.worker import main

if __name__ == "__main__":
    main("register", sys.argv[1:])
