"""The model built from a mesh and a preset: its parameters, topology, interior distance grid,
block grid, melt field and the documented state arrays (docs/model.md)."""
