"""Reference trajectory node of the terrain-following suite."""
