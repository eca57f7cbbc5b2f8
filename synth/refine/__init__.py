"""Adaptive refinement (CEGAR) of the spatial and the belief abstraction (docs/refinement.md)."""
