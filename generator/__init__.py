"""slosh generator: vehicle file -> Kane's-method equations -> CasADi functions and C code."""

__version__ = "0.1.0"
