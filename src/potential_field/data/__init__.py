"""Raw datasets -> canonical Parquet trajectories (the ``ingest`` stage)."""
