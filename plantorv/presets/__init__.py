"""Shipped rig presets (YAML) and label lists."""
