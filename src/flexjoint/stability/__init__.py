"""Stability analysis: the linearised closed loop and the Lyapunov certificate (Sec. IV)."""

from .linear import closed_loop_eigenvalues, closed_loop_matrix

__all__ = ["closed_loop_eigenvalues", "closed_loop_matrix"]
