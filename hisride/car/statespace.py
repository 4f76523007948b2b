"""The mechanics of any car as a named-signal ``control.StateSpace``.

::

    xi_<c>    (road heights, m)        -->  +--------+ --> DOFs, their rates,
    xidot_<c> (road velocities, m/s)   -->  |  mech  |     e_<c>, edot_<c>,
    F_<c>     (HIS strut forces, N)    -->  |        |     accelerations, tyre forces,
    u_<c>     (actuator forces, N)     -->  +--------+     deflections, zdot_b_<c>

States: x1 = Y and x2 = Ydot - M^-1 C_t xi (the velocity less the tyre
damper's instantaneous kick, so that the road velocity never enters the state
equation): x1' = x2 + M^-1 C_t xi, x2' = M^-1 (-C Ydot - K Y + K_t xi + L^T
(F + u)).  The road velocity reaches only the tyre-force outputs, through c_t.
The strut forces reach no signal that feeds the hydraulics (edot has no
feedthrough from F), so the loop with a hydraulic block has no algebraic part.
"""

from __future__ import annotations

import numpy as np

from . import mechanics as mech

__all__ = ["Names", "car_names", "mechanical_block"]


class Names:
    """Signal names of a mechanical block: DOFs, per-corner tags, output names."""

    def __init__(self, dofs, rates, corner_tags, output_tags, body_tags, acc):
        self.dofs = tuple(dofs)                   # one per DOF
        self.rates = tuple(rates)                 # their rates
        self.corner = tuple(corner_tags)          # e_<tag>, xi_<tag>, F_<tag>, u_<tag>
        self.output = tuple(output_tags)          # tyre_force_<tag>, deflection_<tag>
        self.body = tuple(body_tags)              # the body-velocity outputs
        self.acc = tuple(acc)                     # body accelerations, one per body DOF

    def inputs(self) -> list:
        c = self.corner
        return ([f"xi_{t}" for t in c] + [f"xidot_{t}" for t in c] + [f"F_{t}" for t in c]
                + [f"u_{t}" for t in c])

    def outputs(self) -> list:
        c, o = self.corner, self.output
        return (list(self.dofs) + list(self.rates) + [f"e_{t}" for t in c]
                + [f"edot_{t}" for t in c] + list(self.acc)
                + [f"tyre_force_{t}" for t in o] + [f"deflection_{t}" for t in o]
                + list(self.body))

def car_names(car) -> Names:
    """Names for a :class:`~hisride.car.Car`: ``z_<c>``, ``z``, ``theta``, ``phi``;
    rates ``zdot_<c>``, ``zdot``, ``thetadot``, ``phidot``; ``zdot_b_<c>`` the
    body's velocity above each corner."""
    acc = {"z": "bounce_acc", "theta": "roll_acc", "phi": "pitch_acc"}
    rate = {"z": "zdot", "theta": "thetadot", "phi": "phidot"}
    c = car.corner_names
    rates = [f"zdot_{t}" for t in c] + [rate[d] for d in car.body_dofs]
    return Names(car.dofs, rates, c, c, [f"zdot_b_{t}" for t in c],
                 [acc[d] for d in car.body_dofs])


def mechanical_block(car, name: str = "mech", names: Names | None = None, loads=None):
    """The car's mechanics as a ``control.ss`` with named signals (module docstring).

    ``loads`` (a :class:`hisride.car.loads.BodyLoads`) adds the handling
    model: its inertia and gravity terms, its inputs (``a_y``, ``a_x`` or
    ``F_y``) after the others, and the outputs ``load_transfer_<axle>`` [N]
    (and ``a_y`` [m/s^2] in the force form) after the others.
    """
    import control

    names = car_names(car) if names is None else names
    m, c, k = mech.mass_matrix(car), mech.damping_matrix(car), mech.stiffness_matrix(car)
    nl = 0 if loads is None else len(loads.inputs)
    if loads is not None:
        m, k = m + loads.mass, k + loads.stiffness
    kt, ct = mech.road_stiffness(car), mech.road_damping(car)
    nd, nc = m.shape[0], len(car.corners)
    minv = np.linalg.inv(m)
    rows = mech.strut_rows(car)
    g = rows[:, nc:]                                   # body rows: z_b = G q
    z, eye = np.zeros((nd, nc)), np.eye(nd)
    kick = minv @ ct                                   # Ydot = x2 + kick xi
    a = np.block([[np.zeros((nd, nd)), eye], [-minv @ k, -minv @ c]])
    b = np.block([[kick, z, z, z],
                  [minv @ (kt - c @ kick), z, minv @ rows.T, minv @ rows.T]])
    if loads is not None:
        b = np.hstack([b, np.vstack([np.zeros((nd, nl)), minv @ loads.forcing])])
    n_u = 4 * nc + nl
    zx, zu = np.zeros((0, 2 * nd)), np.zeros((0, n_u))

    def u_of(xi=None, xidot=None):
        out = np.zeros((nc if xi is None else xi.shape[0], n_u))
        if xi is not None:
            out[:, :nc] = xi
        if xidot is not None:
            out[:, nc:2 * nc] = xidot
        return out

    blocks_x, blocks_u = [zx], [zu]

    def out(cx, cu):
        blocks_x.append(np.atleast_2d(cx))
        blocks_u.append(np.atleast_2d(cu))

    out(np.hstack([eye, np.zeros((nd, nd))]), np.zeros((nd, n_u)))             # DOFs
    out(np.hstack([np.zeros((nd, nd)), eye]), u_of(kick))                       # rates
    out(np.hstack([rows, np.zeros((nc, nd))]), np.zeros((nc, n_u)))             # e
    out(np.hstack([np.zeros((nc, nd)), rows]), u_of(rows @ kick))               # edot
    body = slice(nc, nd)
    out(a[nd:][body], b[nd:][body])                    # body accelerations (no kick there)
    # tyre forces k_t (xi - z_w) + c_t (xidot - zdot_w)
    ktd, ctd = np.diag(kt[:nc]), np.diag(ct[:nc])
    cx = np.hstack([-np.diag(ktd), np.zeros((nc, nd - nc)), -np.diag(ctd),
                    np.zeros((nc, nd - nc))])
    out(cx, u_of(np.diag(ktd - ctd * np.diag(kick[:nc])), np.diag(ctd)))
    out(np.hstack([rows, np.zeros((nc, nd))]), np.zeros((nc, n_u)))             # deflections
    out(np.hstack([np.zeros((nc, nd)), np.zeros((nc, nc)), g]), np.zeros((nc, n_u)))
    inputs, outputs = names.inputs(), names.outputs()
    if loads is not None:
        tyre_x, tyre_u = blocks_x[-3], blocks_u[-3]
        out(loads.transfer @ tyre_x, loads.transfer @ tyre_u)
        inputs += list(loads.inputs)
        outputs += [f"load_transfer_{x}" for x in loads.axle_names]
        if loads.ay_row is not None:                   # a_y = F_y / m + r . Yddot
            du = loads.ay_row @ b[nd:]
            du[-1] += 1.0 / loads.total_mass
            out(loads.ay_row @ a[nd:], du)
            outputs.append("a_y")
    cmat, dmat = np.vstack(blocks_x), np.vstack(blocks_u)
    states = list(names.dofs) + [f"{d}_rate" for d in names.dofs]
    return control.ss(a, b, cmat, dmat, inputs=inputs, outputs=outputs,
                      states=states, name=name)
