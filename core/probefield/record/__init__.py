"""The run record: the append-only interaction log as the source of truth, and its files."""
