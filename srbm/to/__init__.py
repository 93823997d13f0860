"""Trajectory optimization of the single rigid-body model (paper sections III-IV)."""
