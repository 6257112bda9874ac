"""Seeds: any integer a user gives, reduced to the signed 64-bit seed the hash (physics/rng.py)
takes. Plain Python with no numba, so the batch's up-to-date check can key on it cheaply."""


def reduce_seed(seed) -> int:
    """Any integer as the seed the hash takes: modulo 2**64, as the signed 64-bit integer
    with those bits (0 .. 2**63 - 1 and negative seeds are kept; 2**63 -> -2**63, 2**64 -> 0).
    Plain Python: bake() reduces a --seed once, so every seed is accepted."""
    return (int(seed) + 2**63) % 2**64 - 2**63
