"""Segmentation backends (registry kind ``segmenter``)."""
