"""The register worker service: consumes the register queue (`python -m services.register`)."""
