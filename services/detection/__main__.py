"""`python -m services.detection [celery worker options]`: the detection worker."""

import sys

from services.worker import main

if __name__ == "__main__":
    main("detection", sys.argv[1:])
