"""The codebook worker service: consumes the codebook queue (`python -m services.codebook`)."""
