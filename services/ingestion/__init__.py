"""The ingestion worker service: consumes the ingestion queue (`python -m services.ingestion`)."""
