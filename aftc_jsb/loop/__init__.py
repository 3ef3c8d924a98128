"""The closed loop: the law's arithmetic, the readable law classes, the compiled frame, the
plants and the runner."""
