"""Stability analysis: the linearised closed loop and the Lyapunov certificate (Sec. IV)."""

from .certificate import Certificate, certify
from .certified import Candidate, CertifiedDesign, CertifiedSearch, certified_design
from .conditions import Condition, ConditionKind, matrix_conditions, siso_conditions
from .effective import EffectiveLoop, effective_loop
from .linear import LeastDamped, closed_loop_eigenvalues, closed_loop_matrix, least_damped
from .lipschitz import LipschitzResult, gravity_lipschitz
from .lyapunov import LyapunovFunction

__all__ = [
    "Candidate",
    "Certificate",
    "CertifiedDesign",
    "CertifiedSearch",
    "Condition",
    "ConditionKind",
    "EffectiveLoop",
    "LeastDamped",
    "LipschitzResult",
    "LyapunovFunction",
    "certified_design",
    "certify",
    "closed_loop_eigenvalues",
    "closed_loop_matrix",
    "effective_loop",
    "gravity_lipschitz",
    "least_damped",
    "matrix_conditions",
    "siso_conditions",
]
