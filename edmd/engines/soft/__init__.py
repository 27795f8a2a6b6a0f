"""The soft-sphere reference engine: :mod:`~edmd.engines.soft.engine` (the Python class) and
:mod:`~edmd.engines.soft.kernel` (the numba integrator and forces)."""
