"""The counter-based hash RNG and the coherent noise (MODEL §9)."""

import numpy as np

from burnbake.physics.noise import value_noise
from burnbake.physics.rng import uniform


def test_uniform_is_a_pure_function_and_roughly_uniform():
    draws = np.array([uniform(7, 1, i, 3) for i in range(20000)])
    again = np.array([uniform(7, 1, i, 3) for i in range(20000)])
    assert np.array_equal(draws, again)
    assert draws.min() >= 0.0 and draws.max() < 1.0
    hist, _ = np.histogram(draws, bins=10, range=(0, 1))
    # chi-square with 9 dof: 27.9 is the 0.1% tail
    chi2 = ((hist - 2000) ** 2 / 2000).sum()
    assert chi2 < 27.9


def test_streams_seeds_and_steps_decorrelate():
    a = np.array([uniform(1, 1, i, 0) for i in range(5000)])
    for other in ([uniform(2, 1, i, 0) for i in range(5000)],
                  [uniform(1, 2, i, 0) for i in range(5000)],
                  [uniform(1, 1, i, 1) for i in range(5000)],
                  [uniform(1, 1, i + 1, 0) for i in range(5000)]):
        assert abs(np.corrcoef(a, np.array(other))[0, 1]) < 0.05


def test_value_noise_is_continuous_and_bounded():
    xs = np.linspace(-3.0, 3.0, 2001)
    vals = np.array([value_noise(5, x, 0.37, -1.2) for x in xs])
    assert vals.min() >= 0.0 and vals.max() < 1.0
    assert np.abs(np.diff(vals)).max() < 0.02  # coherent: small steps give small changes
    # equals the lattice hash at integer points' neighbourhood only through interpolation
    assert np.std(vals) > 0.05


def test_constants_a_caller_passes_do_not_compile_copies_of_a_physics_function():
    """numba compiles a callee once per constant argument (Literal[int](2), Literal[int](4), …:
    nine copies of hash4 in a bake, each a full compile on a new install); physics.jit types
    the callers' constants as plain ints, and the draws are the same."""
    import numba
    from numba.core import types

    from burnbake.physics.rng import hash4

    @numba.njit
    def draws(seed, i):
        return (uniform(seed, 1, i, 0), uniform(seed, 2, i, 0), uniform(seed, 5, i, 3),
                hash4(seed, 6, i, 1), hash4(seed, 7, i, 2))

    got = draws(11, 40)
    assert got[:3] == (uniform(11, 1, 40, 0), uniform(11, 2, 40, 0), uniform(11, 5, 40, 3))
    assert got[3:] == (hash4(11, 6, 40, 1), hash4(11, 7, 40, 2))
    for fn in (uniform, hash4):
        assert fn.signatures, fn
        literal = [sig for sig in fn.signatures if any(isinstance(t, types.Literal) for t in sig)]
        assert not literal, literal
