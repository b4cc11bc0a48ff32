"""Pictures of fields and predictions (matplotlib, Agg backend, no screen needed)."""
