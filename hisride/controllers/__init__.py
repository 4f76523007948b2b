"""Active and semi-active suspension control of the half-car, evaluated on the
full LTI model and on the exact model.

Rooms: :mod:`.laws` (the static laws and the checks of a controller's
signals), :mod:`.design` (the H2 / LQG design), :mod:`.evaluation`
(:func:`closed_loop`, :func:`closed_loop_rms`, the evaluation's road fit),
:mod:`.semiactive` (the clipped-optimal law by simulation); everything public
is re-exported here.

Sign conventions
----------------
The actuator forces ``u_l, u_r`` [N] act at the struts, pushing body and wheel
apart (:data:`hisride.statespace.ACTUATOR_INPUTS`); the generalised force is
L^T u with L the strut rows (:func:`hisride.mechanics.strut_rows`).  The
**actuator power** is the power it delivers into the suspension,

    P_j = u_j edot_j   [W],

positive when the actuator drives the motion and negative when it absorbs
energy: a damper law u = -c edot gives P = -c edot^2 <= 0.  A controller is
a ``control.StateSpace`` whose inputs are measured signals of
:func:`hisride.lti` (names from :data:`MEASURABLE`) and whose outputs are
``u_l, u_r``, with u = K(s) y (positive feedback, as ``control.h2syn``).

Laws
----
* :func:`skyhook`: u_j = -c_sky ydot_bj (a damper to the sky at each strut's
  body point); :func:`groundhook`: u_j = +c_gnd ydot_wj (a damper from the
  wheel to the ground: the force on the wheel is -u_j); :func:`damper`:
  u_j = -c edot_j (a passive damper).  All static gains.
* :func:`h2_design`: the H2-optimal (LQG) active suspension for the random
  road at one speed, by ``control.h2syn`` or by ``control.lqr`` +
  ``control.lqe`` (two Riccati equations), on the generalised plant of
  :func:`design_plant`.
* :func:`simulate_clipped`: the clipped-optimal semi-active law (the LQG
  force only when it dissipates, u_j edot_j <= 0), nonlinear, by simulation.

Evaluation
----------
:func:`closed_loop_rms` gives the ride table of any linear controller either
by band-limited H2 on the full LTI model (``method="h2"``) or by quadrature
on the exact model with the controller's frequency response
(``method="quadrature"``, the default).  Both evaluate the road response only
(noise-free sensors); the sensor noise of :func:`design_plant` is a design
device.
"""

from .laws import (ACTUATOR_KEYS, DEFAULT_MEASUREMENTS, MEASURABLE, damper, groundhook, skyhook,
                   zero_controller)
from .evaluation import EVAL_FIT_BAND, ClosedLoopRMS, closed_loop, closed_loop_rms, road_fit
from .design import ActiveDesign, DesignPlant, H2Weights, design_plant, h2_design
from .semiactive import SemiActiveSimulation, simulate_clipped


__all__ = ["MEASURABLE", "ACTUATOR_KEYS", "DEFAULT_MEASUREMENTS", "skyhook", "groundhook",
           "damper", "zero_controller", "H2Weights", "DesignPlant", "design_plant",
           "EVAL_FIT_BAND", "road_fit", "ActiveDesign", "h2_design", "closed_loop",
           "ClosedLoopRMS", "closed_loop_rms", "SemiActiveSimulation", "simulate_clipped"]
