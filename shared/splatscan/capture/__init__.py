"""Capture: 360° video and panoramas to perspective views (ingestion)."""
