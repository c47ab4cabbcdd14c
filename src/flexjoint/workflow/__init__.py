"""The decisions a user gets by default: which design a robot gets (:func:`design`).

The layers below provide the rules (the bandwidth rule and its fit to the command budget,
:mod:`flexjoint.design`; the certified search, :mod:`flexjoint.stability.certified`; the
saturation test, :mod:`flexjoint.reports.actuators`); this part chooses between them, in one
place, for the API and the command line alike.
"""

from .design import DesignResult, design, hold_design

__all__ = ["DesignResult", "design", "hold_design"]
