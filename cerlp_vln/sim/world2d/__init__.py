"""Batched 2D navigation world: numba kernels (``kernels``) behind a thin class (``world``)."""
