"""Analysis of responses and linear systems: step metrics, NRMSE, controllability, margins, S/T, Ω."""

from .fit import nrmse
from .linear import (
    Margins,
    PoleInfo,
    PoleRegion,
    RankReport,
    RegionMembership,
    bandwidth,
    controllability,
    observability,
    pole_info,
    pole_region,
    poles_in_region,
    sensitivity_functions,
    stability_margins,
    zeros,
)
from .metrics import DEFINITIONS, StepMetrics, lti_step_metrics, step_metrics, step_response_exact

__all__ = [
    "DEFINITIONS",
    "Margins",
    "PoleInfo",
    "PoleRegion",
    "RankReport",
    "RegionMembership",
    "StepMetrics",
    "bandwidth",
    "controllability",
    "lti_step_metrics",
    "nrmse",
    "observability",
    "pole_info",
    "pole_region",
    "poles_in_region",
    "sensitivity_functions",
    "stability_margins",
    "step_metrics",
    "step_response_exact",
    "zeros",
]
