"""The REST API service (FastAPI): `uvicorn services.api.app:app` or `splatscan serve`."""
