"""Compiled search kernels (numba, nogil). They import nothing outside this package."""
