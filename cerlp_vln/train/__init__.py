"""Training of the DCLP policy: SAC, replay buffer, curriculum, the collection loop (imports planning/, never the reverse)."""
