"""Controller design from specifications; every design returns a frozen result with all the
intermediate values of its derivation, the controller law and the closed loop.

One import line per module (other design families append theirs below).
"""

from .discretize import c2d, controller_lti, discretize_controller, sampled_lqr  # noqa: F401
from .leadlag import CompensatorDesign, lag_compensator, lead_compensator  # noqa: F401
from .lmi import LMIDesign, LyapunovTest, OmegaRegion, decay_rate_lmi, lyapunov_lmi, region_lmi  # noqa: F401
from .lqr import BrysonWeights, LQRDesign, LQRIDesign, bryson_weights, dlqr, lqr, lqr_integral  # noqa: F401
from .motor import SpeedControlDesign, integral_speed_control, open_loop_voltage  # noqa: F401
from .pid import PDDesign, PIDDesign, PVDesign, pd_design, pid_design, pv_design  # noqa: F401
from .placement import PlacementDesign, place_poles, pole_placement_from_specs  # noqa: F401
from .result import DesignResult, Quantity, SpecCheck  # noqa: F401
from .specs import (  # noqa: F401
    decay_rate_from_settling_time,
    dominant_poles,
    omega_n_from_peak_time,
    omega_n_from_settling_time,
    overshoot_from_zeta,
    peak_time_from,
    settling_time_from,
    zeta_from_overshoot,
)
from .tracking import (  # noqa: F401
    EigenvectorAssignment,
    TrackingDesign,
    eigenvector_assignment,
    tracking_controller,
)
