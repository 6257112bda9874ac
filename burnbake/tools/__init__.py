"""Tools that stand apart from the pipeline: the NumPy oracles the kernels are tested against
(oracles/), the benchmark (`burnbake bench`) and the look's statistics."""
