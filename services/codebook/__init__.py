"""The codebook stage's own Celery tasks (the sharded codebook: docs/shards.md), loaded by
`splatscan worker --stage codebook` in place of the generic stage task."""
