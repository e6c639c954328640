"""Handwheel feedback, the Adaptive Robust steering Controller and the swash-plate controller (chapter 5)."""
