"""Dynamic Window Approach baseline (footprint-aware, acceleration-limited, optional global path)."""
