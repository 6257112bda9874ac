"""Counter-based random numbers: a hash of (seed, stream, index, step) (MODEL §9).

No state is carried between draws, so any element can draw its numbers in any order on any
backend and get the same values: CPU and CUDA bakes agree, and a bake is reproducible.
"""

import numpy as np

from burnbake.physics.jit import device
from burnbake.physics.seeds import reduce_seed  # noqa: F401  (plain Python; here beside the hash it feeds)

# Streams: one per use, so draws for different purposes never collide.
STREAM_THETA = 1
STREAM_NOISE = 2
STREAM_SPAWN = 3
STREAM_ROTATE = 4  # block axes with rotation: random
STREAM_CURL = 5  # the curl-noise potential's lattice (its step argument picks the component)
STREAM_FIRE = 6  # fire particles: spawn site, lifetime, smoke hand-off
STREAM_SMOKE = 7  # smoke particles: spawn site, lifetime, smoulder gate

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_K1 = np.uint64(0xD6E8FEB86659FD93)
_K2 = np.uint64(0xA0761D6478BD642F)
_K3 = np.uint64(0xE7037ED1A0B428DB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@device
def mix64(x):
    """splitmix64's finaliser: a bijective avalanche of a 64-bit word."""
    x = (x ^ (x >> _S30)) * _M1
    x = (x ^ (x >> _S27)) * _M2
    return x ^ (x >> _S31)


@device
def hash4(seed, stream, index, step):
    """A 64-bit hash of four non-negative integers (each taken modulo 2**64)."""
    h = mix64(np.uint64(seed) + _GOLDEN)
    h = mix64(h ^ (np.uint64(stream) * _K1))
    h = mix64(h ^ (np.uint64(index) * _K2))
    return mix64(h ^ (np.uint64(step) * _K3))


@device
def uniform(seed, stream, index, step):
    """A float64 uniform in [0, 1) from the 53 high bits of hash4."""
    return float(hash4(seed, stream, index, step) >> _S11) * _INV53
