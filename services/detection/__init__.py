"""The detection worker service: consumes the detection queue (`python -m services.detection`)."""
