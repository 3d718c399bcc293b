"""Launcher of the terrain-following node suite (``tf-fly``)."""
