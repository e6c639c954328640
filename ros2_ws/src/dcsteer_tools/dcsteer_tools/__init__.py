"""Tooling of the graph: the process launcher, the recorder, the player, the report."""
