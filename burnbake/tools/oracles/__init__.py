"""Slow, obvious NumPy implementations of the model, sharing no code with the kernels."""
