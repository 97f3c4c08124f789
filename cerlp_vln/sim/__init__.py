"""Simulation: renderer-neutral world descriptions, the batched 2D world, BARN."""
