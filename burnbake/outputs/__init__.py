"""What goes out: the time-sampled USD cache (usd/) and the engine exports made from it."""
