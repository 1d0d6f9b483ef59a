"""Execution layer: plan → py_trees behaviour tree → robot (sim, mock, UR3 + Robotiq 2F-85)."""
