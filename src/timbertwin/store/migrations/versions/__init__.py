"""Ordered schema revisions (``r0001_initial`` creates the whole schema)."""
