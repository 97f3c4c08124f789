"""Applications: evaluation runners and (later) the Navigator."""
