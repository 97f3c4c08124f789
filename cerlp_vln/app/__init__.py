<<<<<<< HEAD
"""The application: one tick (Navigator), episodes, recording and replay, evaluation."""
=======
"""Applications: evaluation runners and (later) the Navigator."""
>>>>>>> sim
