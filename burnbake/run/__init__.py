"""What runs it: one bake (bake, sim, frames, the inputs key) and many (batch/)."""
