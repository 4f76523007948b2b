"""The half-car with its nonlinear hydraulic elements, as an ODE x' = f(x, u).

The same mechanics (:func:`hisride.mechanics.mechanical_block`, linear) and
the same lumped network as the LTI model (:func:`hisride.hydraulics.rational.circuit_network`:
node capacitances, valves between nodes, pipes as the modal R-L banks, which
stay linear), with three laws in place of their linearisations:

* an orifice valve (:class:`~hisride.params.OrificeValve`): Delta p = R_0 Q +
  K Q |Q|, i.e. Q = 2 Delta p / (R_0 + sqrt(R_0^2 + 4 K |Delta p|)); valves in
  series add their R_0 and K (they carry one flow);
* a precharged accumulator: p V^n = p_0 V_0^n, gas volume V = V_m - nu with
  nu the fluid volume taken in; gas energy (P V - p_m V_m) / (n - 1) - p_m nu;
* a stroke-dependent chamber (``Cylinder.stroke_dependent``): volume
  V(e) = V_0 + a e (a = +A_p lower, -A_a upper) and squeeze volume
  delta = p V(e) / beta, stored energy V p^2 / (2 beta).  This is mass
  conservation with the linearised equation of state rho = rho_0 (1 + p / beta)
  and flows counted at rho_0; the force on the piston consistent with the
  stored energy is a (p + p^2 / (2 beta)) (the correction is of the order p /
  beta ~ 1e-4 of the force, the order of the equation of state's own error),
  which makes the model conserve energy exactly.

Every pressure is the dynamic part about the static one.  Each node n holds
the squeeze volume delta_n(p_n, e) = C_n p_n + sum_chambers p V_c(e) / beta +
sum_gas nu_g(p_n); a closed circuit conserves sum_n delta_n + a^T e = 0, which
gives the pressure of the node the LTI model eliminates (the same one) from
the others.  States are those of :func:`hisride.lti` in the same order and
units (mechanical states, node pressures in MPa, branch flows in 1e-4 m^3/s),
so with every element linear f(x, u) = A x + B u of the LTI model.

With ``lateral=True`` the mechanics are the handling model's
(:mod:`hisride.car.loads`, acceleration form): the body rolls about the roll
axis (I_x + m_s h_r^2), gravity softens roll by m_s g h_r, and the lateral
acceleration a_y [m/s^2] (ISO 8855: a_y > 0 a left turn) is a fifth input,
loading the body with the roll moment m_s h_r a_y and the wheels with the
couple of the roll centre and the unsprung masses.  The network, the laws,
the states and their units are unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import ModelError, ParameterError
from ..hydraulics.rational import (FLOW_UNIT, PRESSURE_UNIT, check_orders, circuit_network,
                                   pipe_branches)
from ..hydraulics.network import port_areas
from ..mechanics import MECH_OUTPUTS, mechanical_block
from ..params import Accumulator, Branch, OrificeValve, Pipe, Valve, Vehicle
from ..vehicle import check_vehicle

__all__ = ["NonlinearModel", "example_car", "linearised", "ROAD_INPUTS", "LATERAL_INPUT"]

ROAD_INPUTS = ("xi_l", "xi_r", "xidot_l", "xidot_r")
#: The input a lateral model (``NonlinearModel(v, lateral=True)``) adds after
#: :data:`ROAD_INPUTS`: the body's lateral acceleration [m/s^2].
LATERAL_INPUT = "a_y"
_RATES = ("ydot_wl", "ydot_wr", "ydot", "thetadot")
_DOFS = ("y_wl", "y_wr", "y", "theta")
_SIDE = {"left": 0, "right": 1}


def example_car(v: Vehicle | None = None, coefficient: float = 1e12,
                precharge_ratio: float = 0.6) -> Vehicle:
    """A car with every nonlinear element, linearising to ``v`` (default :func:`hisride.typical`).

    The circuits' valves become orifices (R_0 = the linear resistance, K =
    ``coefficient`` [Pa s^2/m^6]); the branch valves orifices given by Cd 0.7
    and the area giving the same K; the accumulators precharged at
    ``precharge_ratio`` p_m with the precharge volume that gives the same mean
    gas volume; both cylinders stroke-dependent.  Its linear models equal
    those of ``v`` (up to rounding in V_m).
    """
    from .. import typical
    v = typical() if v is None else v
    h = v.hydraulics
    if h is None:
        raise ParameterError("v", v.name, "must be an HIS car")
    rho, cd = h.fluid.density, 0.7
    area = math.sqrt(rho / (2 * cd ** 2 * coefficient))

    def valve(e, branch):
        if not isinstance(e, Valve) or isinstance(e, OrificeValve):
            return e
        if branch:
            return OrificeValve(laminar_resistance=e.resistance, discharge_coefficient=cd,
                                area=area)
        return OrificeValve(laminar_resistance=e.resistance, coefficient=coefficient)

    def element(e):
        if isinstance(e, Branch):
            a = e.accumulator
            if not a.is_precharged:
                p0 = precharge_ratio * a.pressure
                v0 = a.gas_volume * (a.pressure / p0) ** (1 / a.polytropic_index)
                a = Accumulator(None, a.pressure, a.polytropic_index, p0, v0)
            return Branch(a, tuple(valve(x, True) for x in e.elements))
        return valve(e, False)

    h = h.map_elements(element)
    h = replace(h, cylinder_left=replace(h.cylinder_left, stroke_dependent=True),
                cylinder_right=replace(h.cylinder_right, stroke_dependent=True))
    return replace(v, name=v.name[:54] + "-nonlinear", hydraulics=h)


def linearised(v: Vehicle) -> Vehicle:
    """The linear car every linear model of ``v`` sees, made explicit.

    Each orifice becomes the linear valve of its ``resistance`` (R_0, or R_eq
    with a ``linearisation_flow``), each precharged accumulator the linear one
    of its mean gas volume, and no chamber is stroke-dependent; so
    :class:`NonlinearModel` of the result is linear (its f = A x + B u of
    :func:`hisride.lti` of ``v``).  A car with no nonlinear element is returned
    as it is.
    """
    h = v.hydraulics
    if h is None:
        return v

    def element(e):
        if isinstance(e, OrificeValve):
            return Valve(e.resistance)
        if isinstance(e, Branch):
            a = e.accumulator
            if a.is_precharged:
                a = Accumulator(a.mean_gas_volume, a.pressure, a.polytropic_index)
            return Branch(a, tuple(element(x) for x in e.elements))
        return e

    lin = h.map_elements(element)
    # None (not given) stays None: only a stroke-dependent chamber changes
    lin = replace(lin, **{side: replace(c, stroke_dependent=None)
                          for side, c in (("cylinder_left", lin.cylinder_left),
                                          ("cylinder_right", lin.cylinder_right))
                          if c.stroke_dependent})
    return v if lin == h else replace(v, hydraulics=lin)


@dataclass
class _Circuit:
    """The arrays of one circuit (physical units)."""
    nd: int                 # dynamic nodes
    k: int                  # eliminated node (index among dynamic nodes)
    keep: np.ndarray        # dynamic nodes kept as states
    cap: np.ndarray         # (nd,) linear capacitance per dynamic node
    ports: list             # [(dyn node, signed area, side, stroke)]
    gas: list               # [(dyn node, V_m, p_m, n)]
    res: list               # [(node_i, node_j, R0, K)] in full-node numbering
    banks: np.ndarray       # (nb, 4): i, j, L, R
    alg: np.ndarray         # full-node indices of the algebraic nodes
    dyn: np.ndarray         # full-node indices of the dynamic nodes
    x_d: np.ndarray         # p_alg = x_d p_dyn + x_q q
    x_q: np.ndarray
    nstates: int


class NonlinearModel:
    """The nonlinear half-car: right-hand side, analytic Jacobian, energy.

    Parameters
    ----------
    v : Vehicle
        An HIS car (a conventional car is linear: use :func:`hisride.lti`).
    branches, segments, orders
        Pipe model order as in :func:`hisride.statespace.assemble`; all None
        (default): the order :func:`hisride.lti` chooses (:func:`hisride.order.lti_order`).
    band_hz : (float, float)
        Band of the automatic order.
    lateral : bool
        False (default): the ride model, inputs the road.  True: the handling
        mechanics of :mod:`hisride.car.loads` (module docstring; needs
        ``body.cg_height`` and both corners' ``roll_centre_height``), and the
        lateral acceleration a_y [m/s^2] as a fifth input.

    Attributes
    ----------
    state_labels, input_labels : list of str
        As :func:`hisride.lti` (inputs ``xi_l, xi_r, xidot_l, xidot_r``
        [m, m, m/s, m/s], then ``a_y`` [m/s^2] with ``lateral``).
    mech_outputs : list of str
        :data:`hisride.mechanics.MECH_OUTPUTS`, then ``load_transfer_axle``
        [N] (half the difference of the dynamic tyre loads, right - left)
        with ``lateral``.
    nstates, ninputs : int
    lateral : bool
    loads : hisride.car.loads.BodyLoads or None
        The body loads of the lateral model (None without ``lateral``).

    Raises
    ------
    ParameterError
        ``lateral=True`` on a car without ``body.cg_height`` or a corner's
        ``roll_centre_height`` (the field is named).
    """

    def __init__(self, v: Vehicle, branches=None, segments=None, orders=None,
                 band_hz=(0.0, 20.0), lateral: bool = False):
        from ..statespace import _check_order
        if not isinstance(lateral, (bool, np.bool_)):
            raise ParameterError("lateral", lateral, "must be True or False")
        v = check_vehicle(v)
        if v.hydraulics is None:
            raise ParameterError("v", v.name, "must be an HIS car (a conventional car is "
                                 "linear: use hisride.lti)")
        if branches is None and segments is None and orders is None:
            from ..order import lti_order
            chosen = lti_order(v, band_hz)
            branches, segments, orders = chosen.branches, chosen.segments, chosen.orders
        else:
            from ..hydraulics.rational import DEFAULT_BRANCHES, DEFAULT_SEGMENTS
            branches, segments = _check_order(DEFAULT_BRANCHES if branches is None else branches,
                                              DEFAULT_SEGMENTS if segments is None else segments)
        self.vehicle, self.order = v, (branches, segments, orders)
        hyd = v.hydraulics
        self.beta = hyd.fluid.bulk_modulus
        orders = check_orders(hyd, orders)
        self.lateral = bool(lateral)
        if self.lateral:
            mech, self.loads = _lateral_block(v)
        else:
            mech, self.loads = mechanical_block(v), None
        self.am, self.bm = np.asarray(mech.A), np.asarray(mech.B)
        self.cm, self.dm = np.asarray(mech.C), np.asarray(mech.D)
        # the columns of the model's inputs u in the mechanics' (the strut
        # forces are columns 4:6): bu u, du u their share of x_m' and y
        if self.lateral:
            cols = [0, 1, 2, 3, list(mech.input_labels).index(LATERAL_INPUT)]
            self.bu, self.du = self.bm[:, cols], self.dm[:, cols]
        else:
            self.bu, self.du = self.bm[:, :4], self.dm[:, :4]
        ix = {n: i for i, n in enumerate(MECH_OUTPUTS)}
        self.rows_e = [ix["e_l"], ix["e_r"]]
        self.rows_ed = [ix["edot_l"], ix["edot_r"]]
        self.circuits = [self._circuit(c, ci, hyd, branches, segments, orders)
                         for ci, c in enumerate(hyd.circuits)]
        self.nm = self.am.shape[0]
        self.nstates = self.nm + sum(c.nstates for c in self.circuits)
        units = [np.ones(self.nm)]
        for c in self.circuits:
            units += [np.full(c.nd - 1, PRESSURE_UNIT), np.full(len(c.banks), FLOW_UNIT)]
        self.units = np.concatenate(units)
        self.state_labels = ["mech_" + s for s in mech.state_labels] + [
            f"his_{c.name}_{kind}{i}" for c, cc in zip(hyd.circuits, self.circuits)
            for kind, idx in (("p", cc.keep), ("q", range(len(cc.banks)))) for i in idx]
        self.input_labels = list(ROAD_INPUTS) + ([LATERAL_INPUT] if self.lateral else [])
        self.ninputs = len(self.input_labels)
        self.mech_outputs = list(MECH_OUTPUTS) + (list(mech.output_labels[len(MECH_OUTPUTS):])
                                                  if self.lateral else [])
        self.linear = all(not r[3] for c in self.circuits for r in c.res) and \
            not any(c.gas for c in self.circuits) and \
            not any(p[3] for c in self.circuits for p in c.ports)

    # ------------------------------------------------------------------ layout
    def _circuit(self, circuit, ci, hyd, branches, segments, orders) -> _Circuit:
        net = circuit_network(circuit, hyd, branches, segments, orders)
        caps = np.array(net.caps, dtype=float)
        dyn = np.where(caps > 0)[0]
        alg = np.where(caps == 0)[0]
        pos = {int(n): i for i, n in enumerate(dyn)}
        beta = self.beta
        # The nonlinear data of the nodes and resistors, walked in the order of Network.walk.
        laws, gas_at = _walk_laws(circuit, hyd, branches, segments, orders, net)
        cap = caps[dyn].copy()
        ports = []
        areas = port_areas(circuit, hyd)
        for node, a, port in zip(net.ports, areas, circuit.ports):
            cyl = hyd.cylinder(port.side)
            stroke = cyl.stroke_dependent
            if stroke:
                cap[pos[node]] -= cyl.volume(port.chamber) / beta
            ports.append((pos[node], float(a), _SIDE[port.side], stroke,
                          cyl.volume(port.chamber)))
        gas = []
        for node, acc in gas_at:            # already dynamic-node indices
            if acc.is_precharged:
                cap[node] -= acc.capacitance
                gas.append((node, acc.mean_gas_volume, acc.pressure, acc.polytropic_index))
        if np.any(cap < -1e-12 * caps[dyn]):  # pragma: no cover - a bookkeeping error
            raise AssertionError("negative linear capacitance")
        cap = np.maximum(cap, 0.0)
        res = []
        for (i, j, r), law in zip(net.resistors, laws):
            r0, kq, _ = law
            # an orifice linearised at a flow amplitude has r > R_0 in the network
            if not kq and not math.isclose(r0, r, rel_tol=1e-12):  # pragma: no cover
                raise AssertionError("resistor walk differs from the network")
            res.append((i, j, r0, kq))
        for i, j, r, kq in res:
            if kq and (i in alg or j in alg):
                raise ParameterError(f"hydraulics.circuits[{ci}]", circuit.name,
                                     "an orifice valve next to a junction without capacitance "
                                     "(a valve directly before a branch) is not supported by "
                                     "the nonlinear model yet")
        banks = np.array(net.banks, dtype=float).reshape(-1, 4)
        n, nb = caps.size, len(banks)
        g = np.zeros((n, n))
        for i, j, r, _ in res:
            g[i, i] += 1 / r
            g[j, j] += 1 / r
            g[i, j] -= 1 / r
            g[j, i] -= 1 / r
        inc = np.zeros((n, nb))
        for b, (i, j, _, _) in enumerate(banks):
            inc[int(i), b], inc[int(j), b] = 1.0, -1.0
        if alg.size:
            gaa = g[np.ix_(alg, alg)]
            x_d = -np.linalg.solve(gaa, g[np.ix_(alg, dyn)])
            x_q = -np.linalg.solve(gaa, inc[alg])
        else:
            x_d, x_q = np.zeros((0, dyn.size)), np.zeros((0, nb))
        k = int(np.argmax(caps[dyn]))
        keep = np.array([i for i in range(dyn.size) if i != k], dtype=int)
        c = _Circuit(dyn.size, k, keep, cap, ports, gas, res, banks, alg, dyn, x_d, x_q,
                     dyn.size - 1 + nb)
        # Newton's stop on p_k: V_m - V_gas loses n p_m eps of pressure to rounding
        c.k_scale = max([g[2] for g in gas if g[0] == k], default=0.0)
        # the per-call matrices
        c.full_of_dyn = np.zeros((n, dyn.size))
        c.full_of_dyn[dyn, np.arange(dyn.size)] = 1.0
        c.full_of_dyn[alg] = x_d
        c.full_of_q = np.zeros((n, nb))
        c.full_of_q[alg] = x_q
        c.inc_dyn = inc[dyn]                      # bank flow i -> j: -1 at j ... (+1 at i)
        ri = np.array([r[0] for r in res], dtype=int)
        rj = np.array([r[1] for r in res], dtype=int)
        c.res_inc = np.zeros((n, len(res)))
        c.res_inc[ri, np.arange(len(res))] = 1.0
        c.res_inc[rj, np.arange(len(res))] -= 1.0
        c.res_inc_dyn = c.res_inc[dyn]
        c.res_paths = [law[2] for law in laws]    # the valves (vehicle paths) of each resistor
        c.r0 = np.array([r[2] for r in res])
        c.kq = np.array([r[3] for r in res])
        c.bank_i = banks[:, 0].astype(int)
        c.bank_j = banks[:, 1].astype(int)
        c.bank_l, c.bank_r = banks[:, 2], banks[:, 3]
        c.dp_of_full = (c.res_inc.T)              # Delta p of each resistor from node pressures
        c.bank_dp = inc.T                         # Delta p over each bank
        return c

    # --------------------------------------------------------------- pressures
    def _node_volumes(self, c, p, e):
        """delta_n, d delta/dp, d2 delta/dp2 and d delta/de (2,) per dynamic node,
        for ``p`` (nd,) and ``e`` (2,), or a record ``p`` (nd, N), ``e`` (2, N)."""
        beta = self.beta
        cap = c.cap.reshape((-1,) + (1,) * (p.ndim - 1))
        delta = cap * p
        ddp = np.broadcast_to(cap, p.shape).copy()
        d2 = np.zeros_like(p)
        dde = np.zeros((c.nd, 2) + p.shape[1:])
        for node, a, side, stroke, v0 in c.ports:
            if stroke:
                vol = v0 + a * e[side]
                if np.any(vol <= 0):
                    raise ModelError(f"a stroke-dependent chamber is empty (extension "
                                     f"{np.max(np.abs(e[side])):.4g} m): outside the model")
                delta[node] += p[node] * vol / beta
                ddp[node] += vol / beta
                dde[node, side] += a * p[node] / beta
        for node, vm, pm, n in c.gas:
            vg, dv, d2v = _gas_volume(p[node], vm, pm, n)
            delta[node] += vm - vg
            ddp[node] += dv
            d2[node] += d2v
        return delta, ddp, d2, dde

    def _state(self, c, x, at, e):
        """(p, q, derivatives) of circuit ``c`` whose states start at ``x[at]``:
        its node pressures [Pa] with the eliminated node solved from volume
        conservation, its bank flows [m^3/s], and :meth:`_eliminated`'s result."""
        z = x[at:at + c.nstates] * self.units[at:at + c.nstates]
        p = np.zeros(c.nd)
        p[c.keep] = z[:c.nd - 1]
        return p, z[c.nd - 1:], self._eliminated(c, p, e)

    def _add_port_forces(self, c, p, force) -> None:
        """Add circuit ``c``'s chamber forces a (p + p^2 / 2 beta if the chamber
        is stroke-dependent, module docstring) on each strut to ``force``."""
        for node, a, side, stroke, v0 in c.ports:
            pk = p[node]
            force[side] += a * (pk + (pk * pk / (2 * self.beta) if stroke else 0.0))

    def _eliminated(self, c, p, e):
        """Solve the conservation law for p_k (in place, for one state or a
        record as :meth:`_node_volumes`); returns the derivatives."""
        areas = np.zeros(2)
        for node, a, side, stroke, v0 in c.ports:
            areas[side] += a
        k = c.k
        delta, ddp, d2, dde = self._node_volumes(c, p, e)
        target = -(delta.sum(axis=0) - delta[k]) - areas @ e
        # Newton on delta_k(p_k) = target: one exact step when node k is linear in p_k
        nonlinear = any(g[0] == k for g in c.gas)
        for _ in range(60 if nonlinear else 1):
            step = (delta[k] - target) / ddp[k]
            p[k] -= step
            delta, ddp, d2, dde = self._node_volumes(c, p, e)
            if np.all(np.abs(step) <= 1e-12 * (np.abs(p[k]) + c.k_scale)):
                break
        return ddp, d2, dde, areas

    def _full_jac(self, c, ddp, dde, areas):
        """d(p_dyn)/dz, d(p_dyn)/de, dq/dz and d(p_full)/dz, d(p_full)/de of
        circuit ``c`` (z its states in physical units, e the strut extensions)."""
        ns = c.nstates
        dp_dz = np.zeros((c.nd, ns))
        dp_dz[c.keep, np.arange(c.nd - 1)] = 1.0
        dp_dz[c.k, :c.nd - 1] = -ddp[c.keep] / ddp[c.k]
        dp_de = np.zeros((c.nd, 2))
        dp_de[c.k] = -(dde.sum(axis=0) + areas) / ddp[c.k]
        dq_dz = np.zeros((len(c.banks), ns))
        dq_dz[:, c.nd - 1:] = np.eye(len(c.banks))
        dfull_dz = c.full_of_dyn @ dp_dz + c.full_of_q @ dq_dz
        dfull_de = c.full_of_dyn @ dp_de
        return dp_dz, dp_de, dq_dz, dfull_dz, dfull_de

    @property
    def resistors(self) -> list:
        """One entry per lumped resistor (consecutive valves are one), in the
        order of :meth:`valve_flows`: (circuit name, valve paths, R_0 [Pa s/m^3],
        K [Pa s^2/m^6]); a pipe-free circuit has no resistor without a valve."""
        return [(circuit.name, paths, float(r0), float(k))
                for circuit, c in zip(self.vehicle.hydraulics.circuits, self.circuits)
                for paths, r0, k in zip(c.res_paths, c.r0, c.kq)]

    def valve_flows(self, x, u, jac=False):
        """Flow Q [m^3/s] through every resistor of :attr:`resistors` at (x, u),
        from R_0 Q + K Q |Q| = Delta p (and dQ/dx, dQ/du with ``jac``)."""
        x = np.asarray(x, dtype=float)
        u = self._input(u)
        nm = self.nm
        y = self.cm @ x[:nm] + self.du @ u
        e = y[self.rows_e]
        flows, dx, du = [], [], []
        at = nm
        for c in self.circuits:
            p, q, (ddp, d2, dde, areas) = self._state(c, x, at, e)
            full = c.full_of_dyn @ p + c.full_of_q @ q
            qr, dq = _orifice(c.dp_of_full @ full, c.r0, c.kq)
            flows.append(qr)
            if jac:
                _, _, _, dfull_dz, dfull_de = self._full_jac(c, ddp, dde, areas)
                dqr = dq[:, None] * c.dp_of_full
                rows = np.zeros((qr.size, x.size))
                rows[:, at:at + c.nstates] = (dqr @ dfull_dz) * self.units[at:at + c.nstates]
                rows[:, :nm] = dqr @ dfull_de @ self.cm[self.rows_e]
                dx.append(rows)
                du.append(dqr @ dfull_de @ self.du[self.rows_e])
            at += c.nstates
        if not jac:
            return np.concatenate(flows)
        return np.concatenate(flows), np.vstack(dx), np.vstack(du)

    # ------------------------------------------------------------------- rhs
    def rhs(self, t, x, u, jac=False):
        """f(x, u) (and its Jacobians df/dx, df/du with ``jac``).

        ``u`` = [xi_l, xi_r, xidot_l, xidot_r] [m, m/s] (then a_y [m/s^2] in a
        lateral model: :attr:`input_labels`); ``x`` in the units of
        :attr:`state_labels` (those of :func:`hisride.lti`).
        """
        x = np.asarray(x, dtype=float)
        u = self._input(u)
        nm = self.nm
        xm = x[:nm]
        y = self.cm @ xm + self.du @ u
        e, ed = y[self.rows_e], y[self.rows_ed]
        force = np.zeros(2)
        out = np.empty_like(x)
        if jac:
            jx = np.zeros((x.size, x.size))
            ju = np.zeros((x.size, self.ninputs))
            dF_dx = np.zeros((2, x.size))
            de_dxm = self.cm[self.rows_e]
            ded_dxm = self.cm[self.rows_ed]
            ded_du = self.du[self.rows_ed]
            de_du = self.du[self.rows_e]
        at = nm
        for c in self.circuits:
            ns = c.nstates
            p, q, (ddp, d2, dde, areas) = self._state(c, x, at, e)
            full = c.full_of_dyn @ p + c.full_of_q @ q
            dpr = c.dp_of_full @ full
            qr, dq = _orifice(dpr, c.r0, c.kq)
            inflow = -(c.res_inc_dyn @ qr) - c.inc_dyn @ q
            src = np.zeros(c.nd)
            for node, a, side, stroke, v0 in c.ports:
                src[node] -= a * ed[side]
            numer = inflow + src - dde @ ed
            pdot = numer / ddp
            qdot = (c.bank_dp @ full - c.bank_r * q) / c.bank_l
            out[at:at + c.nd - 1] = pdot[c.keep] / self.units[at:at + c.nd - 1]
            out[at + c.nd - 1:at + ns] = qdot / self.units[at + c.nd - 1:at + ns]
            self._add_port_forces(c, p, force)
            if jac:
                sl = slice(at, at + ns)
                dp_dz, dp_de, dq_dz, dfull_dz, dfull_de = self._full_jac(c, ddp, dde, areas)
                dqr = dq[:, None] * c.dp_of_full
                dinflow_dz = -(c.res_inc_dyn @ (dqr @ dfull_dz)) - c.inc_dyn @ dq_dz
                dinflow_de = -(c.res_inc_dyn @ (dqr @ dfull_de))
                # d dde/dp (stroke chambers) and d ddp/de
                ddde_dp = np.zeros((c.nd, 2))
                dddp_de = np.zeros((c.nd, 2))
                for node, a, side, stroke, v0 in c.ports:
                    if stroke:
                        ddde_dp[node, side] += a / self.beta
                        dddp_de[node, side] += a / self.beta
                # numer = inflow + src - dde ed ; pdot = numer / ddp
                dnum_dz = dinflow_dz - (ddde_dp @ ed)[:, None] * dp_dz
                dnum_de = dinflow_de - (ddde_dp @ ed)[:, None] * dp_de
                dnum_ded = -dde.copy()
                for node, a, side, stroke, v0 in c.ports:
                    dnum_ded[node, side] -= a
                dden_dz = d2[:, None] * dp_dz
                dden_de = d2[:, None] * dp_de + dddp_de
                dpdot_dz = dnum_dz / ddp[:, None] - (numer / ddp ** 2)[:, None] * dden_dz
                dpdot_de = dnum_de / ddp[:, None] - (numer / ddp ** 2)[:, None] * dden_de
                dpdot_ded = dnum_ded / ddp[:, None]
                dqdot_dz = (c.bank_dp @ dfull_dz - c.bank_r[:, None] * dq_dz) / c.bank_l[:, None]
                dqdot_de = (c.bank_dp @ dfull_de) / c.bank_l[:, None]
                dz_dz = np.vstack([dpdot_dz[c.keep], dqdot_dz])
                dz_de = np.vstack([dpdot_de[c.keep], dqdot_de])
                dz_ded = np.vstack([dpdot_ded[c.keep], np.zeros((len(q), 2))])
                scale = self.units[sl]
                jx[sl, sl] = dz_dz * scale[None, :] / scale[:, None]
                jx[sl, :nm] = (dz_de @ de_dxm + dz_ded @ ded_dxm) / scale[:, None]
                ju[sl] = (dz_de @ de_du + dz_ded @ ded_du) / scale[:, None]
                # forces
                dfp = np.zeros((2, c.nd))
                for node, a, side, stroke, v0 in c.ports:
                    dfp[side, node] += a * (1 + (p[node] / self.beta if stroke else 0.0))
                dF_dx[:, sl] += (dfp @ dp_dz) * scale[None, :]
                dF_e = dfp @ dp_de
                dF_dx[:, :nm] += dF_e @ de_dxm
                ju[:nm] += self.bm[:, 4:6] @ (dF_e @ de_du)
            at += ns
        out[:nm] = self.am @ xm + self.bu @ u + self.bm[:, 4:6] @ force
        if jac:
            jx[:nm] += self.bm[:, 4:6] @ dF_dx
            jx[:nm, :nm] += self.am
            ju[:nm] += self.bu
            return out, jx, ju
        return out

    def jacobian(self, t, x, u):
        """df/dx at (x, u)."""
        return self.rhs(t, x, u, jac=True)[1]

    # ------------------------------------------------------------- energy
    def power(self, x, u):
        """(P_in, P_dissipated, E_stored) [W, W, J] at (x, u).

        P_in is the road's power on the tyres (tyre force times road
        velocity) and, in a lateral model, the power of the inertial load of
        a_y on the body and the wheels, a_y Q . Ydot (Q the generalised
        force per unit a_y of :class:`hisride.car.loads.BodyLoads`, Ydot the
        rates of y_wl, y_wr, y, theta); the dissipation sums the tyre and
        strut dampers, the valves (Delta p Q) and the pipe branches (R q^2);
        the stored energy the kinetic, the springs', the tyres', the fluid
        inertia, the node compressibility (incl. stroke chambers) and the gas,
        and in a lateral model the roll about the roll axis, 1/2 m_s (h_r
        thetadot)^2, and gravity's (negative) roll stiffness, -1/2 m_s g h_r
        theta^2 (the loads' dM and dK).
        """
        v = self.vehicle
        x = np.asarray(x, dtype=float)
        u = self._input(u)
        nm = self.nm
        y = self.cm @ x[:nm] + self.du @ u
        ix = {n: i for i, n in enumerate(MECH_OUTPUTS)}
        yw = y[[ix["y_wl"], ix["y_wr"]]]
        ywd = y[[ix["ydot_wl"], ix["ydot_wr"]]]
        e, ed = y[self.rows_e], y[self.rows_ed]
        corners = (v.left, v.right)
        kt = np.array([c.tyre_stiffness for c in corners])
        ct = np.array([c.tyre_damping for c in corners])
        ks = np.array([c.spring_stiffness for c in corners])
        cs = np.array([c.damper for c in corners])
        mu = np.array([c.unsprung_mass for c in corners])
        xi, xid = u[:2], u[2:4]
        ft = kt * (xi - yw) + ct * (xid - ywd)
        p_in = float(ft @ xid)
        diss = float(ct @ (xid - ywd) ** 2 + cs @ ed ** 2)
        stored = 0.5 * float(kt @ (xi - yw) ** 2 + ks @ e ** 2 + mu @ ywd ** 2)
        stored += 0.5 * (v.body.mass * y[ix["ydot"]] ** 2
                         + v.body.roll_inertia * y[ix["thetadot"]] ** 2)
        if self.loads is not None:
            rates = y[[ix[n] for n in _RATES]]
            dofs = y[[ix[n] for n in _DOFS]]
            p_in += float(u[4] * (self.loads.forcing[:, 0] @ rates))
            stored += 0.5 * float(rates @ self.loads.mass @ rates
                                  + dofs @ self.loads.stiffness @ dofs)
        at = nm
        for c in self.circuits:
            ns = c.nstates
            p, q, _ = self._state(c, x, at, e)
            full = c.full_of_dyn @ p + c.full_of_q @ q
            dpr = c.dp_of_full @ full
            qr, _ = _orifice(dpr, c.r0, c.kq)
            diss += float(dpr @ qr + c.bank_r @ q ** 2)
            stored += 0.5 * float(c.bank_l @ q ** 2) + 0.5 * float(c.cap @ p ** 2)
            for node, a, side, stroke, v0 in c.ports:
                if stroke:
                    stored += 0.5 * (v0 + a * e[side]) * p[node] ** 2 / self.beta
            for node, vm, pm, n in c.gas:
                stored += _gas_energy(p[node], vm, pm, n)
            at += ns
        return p_in, diss, stored

    def outputs(self, x, u):
        """The mechanical outputs (:attr:`mech_outputs`) at (x, u): (nouts,) for
        x (nstates,), u (ninputs,); (nouts, N) for a record x (nstates, N),
        u (ninputs, N) (vectorised over samples)."""
        x = np.asarray(x, dtype=float)
        u = self._input(u)
        if x.ndim == 2:
            force = np.zeros((2, x.shape[1]))
            for c, p in zip(self.circuits, self._pressure_records(x, u)):
                self._add_port_forces(c, p, force)
            return self.cm @ x[:self.nm] + self.du @ u + self.dm[:, 4:6] @ force
        force = self._forces(x, u)
        full_u = np.concatenate([u[:4], force, np.zeros(2), u[4:]])
        return self.cm @ x[:self.nm] + self.dm @ full_u

    def _input(self, u) -> np.ndarray:
        """``u`` as floats, checked to hold :attr:`ninputs` rows."""
        u = np.asarray(u, dtype=float)
        if u.ndim not in (1, 2) or u.shape[0] != self.ninputs:
            raise ParameterError("u", u.shape, f"must hold the model's {self.ninputs} inputs "
                                 f"({', '.join(self.input_labels)}) in its first axis")
        return u

    def _forces(self, x, u):
        y = self.cm @ x[:self.nm] + self.du @ u
        e = y[self.rows_e]
        force = np.zeros(2)
        at = self.nm
        for c in self.circuits:
            p, _, _ = self._state(c, x, at, e)
            self._add_port_forces(c, p, force)
            at += c.nstates
        return force

    def port_pressures(self, x, u):
        """{``p_<side>_<chamber>``: dynamic chamber pressure [Pa]} at (x, u).

        ``x`` (nstates,) and ``u`` (ninputs,) give floats; ``x`` (nstates, N)
        and ``u`` (ninputs, N), a record, give arrays (N,) (vectorised over
        samples).
        """
        x = np.asarray(x, dtype=float)
        u = self._input(u)
        if x.ndim == 1:
            return {k: float(v[0]) for k, v in self.port_pressures(x[:, None], u[:, None]).items()}
        out = {}
        for circuit, c, p in zip(self.vehicle.hydraulics.circuits, self.circuits,
                                 self._pressure_records(x, u)):
            for port, (node, *_rest) in zip(circuit.ports, c.ports):
                out[f"p_{port.side}_{port.chamber}"] = p[node]
        return out

    def _pressure_records(self, x, u) -> list:
        """The dynamic node pressures (nd, N) [Pa] of each circuit over a record."""
        e = self.cm[self.rows_e] @ x[:self.nm] + self.du[self.rows_e] @ u
        out = []
        at = self.nm
        for c in self.circuits:
            p = np.zeros((c.nd, x.shape[1]))
            p[c.keep] = x[at:at + c.nd - 1] * self.units[at:at + c.nd - 1, None]
            self._eliminated(c, p, e)
            out.append(p)
            at += c.nstates
        return out

    def nlsys(self, name: str | None = None):
        """The model as a python-control ``nlsys`` (states, inputs and outputs named).

        Inputs :attr:`input_labels`, outputs :attr:`mech_outputs`.
        """
        import control
        from ..params import safe_name
        return control.nlsys(
            lambda t, x, u, params: self.rhs(t, x, u),
            lambda t, x, u, params: self.outputs(x, u),
            inputs=self.input_labels, outputs=self.mech_outputs, states=self.state_labels,
            name=safe_name(name or self.vehicle.name))


def _lateral_block(v: Vehicle):
    """The handling mechanics of the half-car ``v`` (:func:`hisride.mechanics.mechanical_block`
    with the body loads of :func:`hisride.car.loads.body_loads`, acceleration
    form: inputs ... then ``a_y``) and the loads."""
    from ..car.loads import body_loads
    from ..car.params import Car, from_vehicle
    from ..car.statespace import Names
    from ..car.statespace import mechanical_block as corner_block
    from ..mechanics import DOFS
    if v.body.cg_height is None:
        raise ParameterError("body.cg_height", None,
                             "must be given for the lateral model (lateral=True): the height "
                             "of the body's centre of mass above the ground [m], e.g. 0.55")
    for side in ("left", "right"):
        if getattr(v, side).roll_centre_height is None:
            raise ParameterError(f"{side}.roll_centre_height", None,
                                 "must be given for the lateral model (lateral=True): the "
                                 "height of the axle's roll centre above the ground [m], "
                                 "e.g. 0.05")
    full = from_vehicle(v)
    car = Car("layout", full.body, full.corners)       # the mechanics: no hydraulics
    loads = body_loads(car)
    names = Names(DOFS, _RATES, ("l", "r"), ("left", "right"), ("ydot_bl", "ydot_br"),
                  ("bounce_acc", "roll_acc"))
    return corner_block(car, "mech", names, loads=loads), loads


def _orifice(dp, r0, k):
    """Flow through each resistor and dQ/d(Delta p): R_0 Q + K Q |Q| = Delta p."""
    root = np.sqrt(r0 * r0 + 4 * k * np.abs(dp))
    q = 2 * dp / (r0 + root)
    return q, 1.0 / root      # dQ/dDp = 1 / (R_0 + 2 K |Q|) = 1 / root


def _gas_volume(p, vm, pm, n):
    """Gas volume V, d(nu)/dp = -dV/dp and its derivative, at dynamic pressure p."""
    big = pm + p
    if np.any(big <= 0):
        raise ModelError(f"an accumulator's gas pressure reached vacuum (dynamic pressure "
                         f"{np.min(p):.4g} Pa, static {pm:.4g} Pa): outside the model")
    vg = vm * (pm / big) ** (1.0 / n)
    dnu = vg / (n * big)
    d2nu = -dnu * (1.0 + 1.0 / n) / big
    return vg, dnu, d2nu


def _gas_energy(p, vm, pm, n):
    """Gas energy about the mean: int (P - p_m) d nu [J]."""
    big = pm + p
    vg = vm * (pm / big) ** (1.0 / n)
    nu = vm - vg
    if n == 1.0:
        return pm * vm * math.log(vm / vg) - pm * nu
    return (big * vg - pm * vm) / (n - 1) - pm * nu


def _walk_laws(circuit, hyd, branches, segments, orders, net):
    """The (R0, K, valve paths) of each resistor of ``net`` and the (dyn node,
    Accumulator) of each accumulator, in the order :meth:`Network.walk` lays
    them (consecutive valves are one resistor: their R0 and K add)."""
    from ..hydraulics.rational import Network, _circuit_index, _circuit_path, _order_of
    fluid = hyd.fluid
    laws, gas = [], []

    class Walker(Network):
        def attach(self, node, pending, cap, acc=None):
            if pending[0] == 0:
                self.caps[node] += cap
                out = node
            else:
                out = self.node(cap)
                self.resistors.append((node, out, pending[0]))
                laws.append(pending)
            if acc is not None:
                gas.append((out, acc))
            return out

        def walk(self, elements, node, path=""):
            pending = (0.0, 0.0, ())
            beta = fluid.bulk_modulus
            for i, e in enumerate(elements):
                here = f"{path}.elements[{i}]"
                if isinstance(e, Valve):
                    # an orifice's own law: its R_0, whatever flow the linear models assume
                    if isinstance(e, OrificeValve):
                        r0, kq = e.laminar_resistance, e.orifice_coefficient(fluid.density)
                    else:
                        r0, kq = e.resistance, 0.0
                    pending = (pending[0] + r0, pending[1] + kq, pending[2] + (here,))
                elif isinstance(e, Pipe):
                    nbr, nseg = _order_of(here, branches, segments, orders)
                    ell = e.length / nseg
                    half = e.area * ell / beta / 2
                    inert, res = pipe_branches(e, fluid, nbr)
                    node = self.attach(node, pending, half)
                    pending = (0.0, 0.0, ())
                    for k in range(nseg):
                        nxt = self.node(half if k == nseg - 1 else 2 * half)
                        for lk, rk in zip(inert, res):
                            self.banks.append((node, nxt, lk * ell, rk * ell))
                        node = nxt
                elif isinstance(e, Branch):
                    junction = node if pending[0] == 0 else self.attach(node, pending, 0.0)
                    pending = (0.0, 0.0, ())
                    end, tail = self.walk(e.elements, junction, here)
                    self.attach(end, tail, e.accumulator.capacitance, e.accumulator)
                    node = junction
            return node, pending

    from ..hydraulics.network import chamber_capacitance
    cch = chamber_capacitance(circuit, hyd)
    w = Walker([], [], [], [])
    start = w.node(float(cch[0]))
    path = _circuit_path(_circuit_index(circuit, hyd))
    end, pending = w.walk(circuit.elements, start, path)
    w.attach(end, pending, float(cch[1]))
    if w.caps != net.caps or w.banks != net.banks or \
            [r[:2] for r in w.resistors] != [r[:2] for r in net.resistors]:  # pragma: no cover
        raise AssertionError("the nonlinear walk differs from the LTI network")
    dyn = {int(n): i for i, n in enumerate(np.where(np.array(net.caps) > 0)[0])}
    return laws, [(dyn[n], a) for n, a in gas]
