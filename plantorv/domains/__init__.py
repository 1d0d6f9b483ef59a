"""PDDL domain files and ASP rule files, shipped as package data (read via importlib.resources)."""
