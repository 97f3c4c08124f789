"""The application: one tick (Navigator), episodes, recording and replay, evaluation."""
