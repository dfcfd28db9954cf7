"""Inspection checks: rules as data (``rulesets/*.yaml``) evaluated on the asset register and
the walkable floor of each storey (docs/checks.md)."""
