"""The application: the assembly point, one tick (Navigator), episodes, recording and replay."""
