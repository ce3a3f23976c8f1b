"""Run and sweep folders -> one tidy DataFrame, its queries, exports and listings (docs/architecture.md, floor 7)."""
