"""MJCF models shipped with wrist-gym (package data, located with importlib.resources)."""
