"""Plant simulation node of the terrain-following suite."""
