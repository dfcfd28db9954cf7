"""As designed against as built: a building's IFC design model checked against the scan's
register (docs/design-check.md). ``splatscan.design.run.run_design_check`` is the entry."""
