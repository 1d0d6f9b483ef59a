"""Perception layer: one RGB-D frame → grounded object set (a :class:`plantorv.model.Scene`)."""
