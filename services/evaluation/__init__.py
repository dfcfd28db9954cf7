"""The evaluation worker service: consumes the evaluation queue (`python -m services.evaluation`)."""
