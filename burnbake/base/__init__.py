"""What every floor may use: errors, limits (config), signals (interrupt), threads, the version,
and the --frames and --layers every reader of a cache is asked for (framespec).

The standard library only, so that the console script, the batch's key check and the CLI's
--help import it without numba, USD or trimesh.
"""
