"""The service platform's plumbing: settings, database, object storage, task queue.

The only place in the library that may import SQLAlchemy, Celery, Redis or MinIO; the stage
code (``splatscan.capture`` … ``splatscan.evaluate``) never imports this package."""
