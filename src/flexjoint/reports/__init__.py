"""Reports: metrics of a simulation, the SISO-versus-MIMO comparison, text pages and figures."""

from .compare import Comparison, compare
from .metrics import METRICS, metrics

__all__ = ["METRICS", "Comparison", "compare", "metrics"]
