"""The reconstruction worker service: consumes the reconstruction queue (`python -m services.reconstruction`)."""
