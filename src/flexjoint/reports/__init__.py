"""Reports: metrics of a simulation, the SISO-versus-MIMO comparison, text pages and figures."""

from .claims import Claim, check_claims
from .compare import Comparison, compare
from .metrics import METRICS, MOTOR_METRICS, metrics, motor_metrics

__all__ = ["METRICS", "MOTOR_METRICS", "Claim", "Comparison", "check_claims", "compare", "metrics", "motor_metrics"]
