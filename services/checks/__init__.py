"""The checks worker service: consumes the checks queue (`python -m services.checks`)."""
