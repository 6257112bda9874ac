"""What every floor may use: errors, limits (config), signals (interrupt), threads, the version.

The standard library only, so that the console script, the batch's key check and the CLI's
--help import it without numba, USD or trimesh.
"""
