"""The asset register: where each asset is, its evidence, and the exports (docs/register.md)."""
