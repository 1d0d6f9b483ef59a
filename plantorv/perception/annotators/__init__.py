"""Embedded annotation backends (registry kind ``annotator``)."""
