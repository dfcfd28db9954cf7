"""The REST API service (FastAPI): `python -m services.api` (the deployments) or `splatscan serve`."""
