"""Compiled (numba) kernels of the batched core and the scripted controller.

Every kernel here computes, operation by operation, what the Python code it
stands for computes, so that a batch of teams gives bit for bit what one
team gives through the Python API. :mod:`formation_env.kernels.scalar` holds
the scalar helpers whose numba forms would otherwise differ from CPython's
(``math.hypot`` and ``math.dist`` use CPython's own correctly rounded
algorithm, not the C library's ``hypot``).
"""
