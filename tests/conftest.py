import os

# keep numba/torch from oversubscribing the 2-core machine during tests
os.environ.setdefault("OMP_NUM_THREADS", "2")
os.environ.setdefault("MKL_NUM_THREADS", "2")
