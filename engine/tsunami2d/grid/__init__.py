"""Neighbour search shared by every particle model: cell grid, re-sorting by cell, Verlet lists
with skin, chunks for the fused pass and the pairs between them."""
