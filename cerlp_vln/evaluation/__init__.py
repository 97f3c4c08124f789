"""Evaluations of the assembled stack: ``eval vln``, ``eval barn``, the cross-embodiment table,
the calibration-in-simulation table, the speed benchmarks, and their pictures."""
