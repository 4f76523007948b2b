"""A compiled (numba) form of :class:`~hisride.nonlinear.NonlinearModel` and a
fixed-step, L-stable integrator for it: the fast path of
:func:`hisride.nonlinear.simulate`.

:func:`compile_model` flattens a model into numpy arrays (the circuits'
nodes, resistors, banks, ports and gas springs concatenated with global
indices, the network's linear maps as sparse triplets) and the
``@numba.njit(cache=True)`` kernels evaluate f(x, u), df/dx, the strut
forces, the power balance and the stored energy from them: equal to
:meth:`NonlinearModel.rhs`, :meth:`~NonlinearModel.jacobian`,
:meth:`~NonlinearModel.outputs` and :meth:`~NonlinearModel.power` to ~1e-12
(tests/test_nonlinear_fast.py), some 150 times faster (f 1 us, df/dx 8 us
for the 34 states of the example car, against 160 and 520 us).

:func:`integrate` is the two-stage, stiffly accurate SDIRK method with
gamma = 1 - 1/sqrt(2) (Alexander 1977; Hairer & Wanner, *Solving ODEs II*,
IV.6): order 2 and L-stable, so the chamber poles (to -1.1e5 rad/s) are
damped in one step instead of ringing at Nyquist as with the trapezoidal
rule, and one-step, so a step boundary sits on every breakpoint of the road
(the input's left limit used at the step ending there).  Both stages share
the matrix I - gamma h J: a simplified Newton iteration (Hairer's
contraction test on the RMS of the correction over atol + rtol |x|) applies
its inverse, kept over many steps and recomputed, with a fresh Jacobian,
only after an iteration contracted by less than 0.3 or failed (then full
Newton; a stage that does not converge even so is an error, never NaN).
The road's work and the dissipation are the method's own quadrature,
h ((1 - gamma) P(X_1) + gamma P(X_2)).

The kernels take the model's inputs, 4 (the road: xi_l, xi_r, xidot_l,
xidot_r) or 5 (and a lateral model's a_y [m/s^2], whose column of the
mechanics, and its load's power a_y Q . Ydot and energies, are separate
fields used only then, so the ride model's arithmetic is unchanged).

Notes
-----
The step.  :func:`hisride.nonlinear.simulate` divides the output step into
equal steps of at most 1 ms (at its default rtol 1e-5; shorter as sqrt(rtol)
for a smaller one): one step per sample at 1 kHz.  Measured on the example
car against Radau (``benchmarks/bench_nonlinear.py``: the first 0.5 s of
the 60 s average-road record; and the tests):

* in the ride band (0-20 Hz, over which the model's pipe order is fitted)
  every main output (body accelerations, strut deflections, tyre forces) is
  within ~1e-4 (RMS difference over RMS: 1.1e-4 at 1 ms, 3.5e-5 at 0.5 ms);
  a small sine dwell reproduces the linear FRF to 0.1 % and 0.04 deg at
  1-9 Hz;
* broadband, the strut deflections and tyre forces stay within ~5e-4, but
  the body accelerations carry the pipe resonances at 220-250 Hz (damping
  ratios 0.003-0.05), which the method shifts in frequency by ~(omega h)^2 /
  24 (8 % at 1 ms, 2 % at 0.5 ms): the bounce acceleration differs by 15 %
  RMS (8 % at 0.5 ms, 2.4 % at 0.25 ms; order 2), the roll acceleration by
  2-4 % (1.3 % at 0.25 ms).  Records whose peaks or spectra above ~100 Hz
  matter want ``max_step=2.5e-4``;
* the energy balance closes to the integration error, O(h^2) (SDIRK2 is not
  algebraically stable): 6.5e-5 of the road's work at 1 ms on the bump of
  tests/test_nonlinear.py, 4e-6 at 0.25 ms, 6e-7 at 0.1 ms.

1 ms keeps the 60 s record at 0.6-1.1 s on one core (55-100 x real time,
as the shared machine's load varies; 2.3 Newton iterations per stage, and a
Jacobian with an inversion, ~25 us, every ~10 steps); 0.5 ms takes 0.9-1.7 s,
0.25 ms 1.3-2.2 s.

numba compiles the kernels once (some 50 s) and caches them on disk next to
this file; a new process loads them in ~0.3 s (:func:`warm_up`).
"""

from __future__ import annotations

import math
import weakref

import numba as nb
import numpy as np

from ..errors import ModelError, ParameterError
from ..mechanics import MECH_OUTPUTS
from .model import NonlinearModel

__all__ = ["FastModel", "compile_model", "integrate", "warm_up", "GAMMA", "DEFAULT_STEP"]

#: The SDIRK diagonal, 1 - 1/sqrt(2): the value that makes the two-stage,
#: stiffly accurate method L-stable and of order 2.
GAMMA = 1.0 - 1.0 / math.sqrt(2.0)

#: Longest internal step [s] of :func:`hisride.nonlinear.simulate`'s fast path
#: at its default rtol (the module notes give the accuracy it buys).
DEFAULT_STEP = 1e-3

# ------------------------------------------------------------------- layout
# Every array a kernel reads lives in one float buffer F and one int buffer I,
# every scratch array in one float buffer W: a call between numba functions
# increfs and decrefs each array it passes, and with the ~75 arrays of a tuple
# this doubled the right-hand side's time, so the kernels take three.  I starts
# with the offset tables: float field k starts at F[I[k]], int field k at
# I[I[_I0 + k]], work field k at W[I[_W0 + k]].
_FLOAT = (
    "am",          # (nm, nm) mechanics x_m' = am x_m + bm [u; F]
    "bm",          # (nm, 6)
    "cee",         # (4, nm) rows e_l, e_r, edot_l, edot_r of the outputs on x_m
    "dee",         # (4, 4) ... on the road inputs u[:4]
    "cpow",        # (8, nm) rows y_wl, y_wr, ydot_wl, ydot_wr, ydot, thetadot, y, theta on x_m
    "dpow",        # (8, 4) ... on u[:4]
    "corner",      # (5, 2) k_t, c_t, k_s, c_s, m_u of the left and right corners
    "body",        # (2,) m_s, I
    # a lateral model's a_y = u[4] (zeros in a ride model): its column of the
    # mechanics (nm,), of cee's rows (4,) and of cpow's (8,); the body loads'
    # (3, 4): Q, diag dM, diag dK over the DOFs y_wl, y_wr, y, theta
    "bay", "deay", "dpay", "load",
    "beta",        # (1,) bulk modulus [Pa]
    "units",       # (ns,) state units
    "cap",         # (nd,) linear capacitance of each dynamic node [m^3/Pa]
    "sab",         # (nd, 2) stroke chambers' a / beta = d(ddp)/de = d(dde)/dp
    "pa",          # (nd, 2) signed piston areas of each node on each side [m^2]
    "circ_area",   # (nc, 2) net piston area of each circuit on each side
    "circ_vm",     # (nc,) gas volume at the eliminated node (its rounding scale)
    "port_a", "port_stroke", "port_v0",        # (np,) area, stroke-dependent 1/0, V_0
    "gas_vm", "gas_pm", "gas_n",               # (ng,) sorted by node
    "mr_v", "md_v", "mi_v", "mq_v",            # triplet values (see _INT)
    "r0", "kq",    # (nr,) resistor laws Delta p = R0 Q + K Q |Q|
    "bank_l", "bank_r",                        # (nb,)
)
_INT = (
    "dims",        # nm, ns, nd, npq, nr, nc, np, ng, nu (4 or 5 inputs)
    "circ_lo", "circ_hi", "circ_k", "circ_newton",   # (nc,) node range, eliminated node,
                                                     # Newton needed (gas at it)
    "port_node", "port_side",                  # (np,)
    "gas_node",    # (ng,)
    "gas_ptr",     # (nd + 1,) gas springs of node n: gas_ptr[n]:gas_ptr[n + 1]
    "node_circ",   # (nd,)
    "pq_state",    # (npq,) state of each entry of pq = [node pressures, bank flows], -1
    # triplets (row, col): Delta p_r = MR pq; inflow = MD q_res + MI pq; q' = MQ pq
    "mr_r", "mr_c", "md_r", "md_c", "mi_r", "mi_c", "mq_r", "mq_c",
)
_WORK = (
    "pq", "ddp", "d2", "dde", "dpr", "qr", "dq", "infl", "force", "eed", "lin", "pk", "ypow",
    "dpq", "ddpr", "dinfl", "dforce",
)
(F_AM, F_BM, F_CEE, F_DEE, F_CPOW, F_DPOW, F_CORNER, F_BODY, F_BAY, F_DEAY, F_DPAY, F_LOAD,
 F_BETA, F_UNITS, F_CAP, F_SAB, F_PA, F_CIRC_AREA, F_CIRC_VM, F_PORT_A, F_PORT_STROKE, F_PORT_V0, F_GAS_VM, F_GAS_PM,
 F_GAS_N, F_MR_V, F_MD_V, F_MI_V, F_MQ_V, F_R0, F_KQ, F_BANK_L, F_BANK_R) = range(len(_FLOAT))
(I_DIMS, I_CIRC_LO, I_CIRC_HI, I_CIRC_K, I_CIRC_NEWTON, I_PORT_NODE, I_PORT_SIDE, I_GAS_NODE,
 I_GAS_PTR, I_NODE_CIRC, I_PQ_STATE, I_MR_R, I_MR_C, I_MD_R, I_MD_C, I_MI_R, I_MI_C, I_MQ_R,
 I_MQ_C) = range(len(_INT))
(W_PQ, W_DDP, W_D2, W_DDE, W_DPR, W_QR, W_DQ, W_INFL, W_FORCE, W_EED, W_LIN, W_PK, W_YPOW,
 W_DPQ, W_DDPR, W_DINFL, W_DFORCE) = range(len(_WORK))
_NF = len(_FLOAT)
_I0 = _NF + 1                   # int-field offset table
_W0 = _I0 + len(_INT) + 1       # work-field offset table
_HEAD = _W0 + len(_WORK) + 1


def _triplets(m):
    """The nonzero entries of ``m`` as (rows, cols, values)."""
    r, c = np.nonzero(m)
    return r, c, m[r, c]


def _arrays(model: NonlinearModel) -> dict:
    """The named arrays of ``model`` (physical units inside, state units at the edges)."""
    v = model.vehicle
    ix = {n: i for i, n in enumerate(MECH_OUTPUTS)}
    rows_ee = list(model.rows_e) + list(model.rows_ed)
    rows_pow = [ix[n] for n in ("y_wl", "y_wr", "ydot_wl", "ydot_wr", "ydot", "thetadot", "y",
                                "theta")]
    corners = (v.left, v.right)
    corner = np.array([[getattr(c, a) for c in corners] for a in
                       ("tyre_stiffness", "tyre_damping", "spring_stiffness", "damper",
                        "unsprung_mass")])
    circuits = model.circuits
    nd_tot = sum(c.nd for c in circuits)
    nb_tot = sum(len(c.banks) for c in circuits)
    nr_tot = sum(len(c.res) for c in circuits)
    npq = nd_tot + nb_tot
    beta = model.beta
    cap = np.zeros(nd_tot)
    sab = np.zeros((nd_tot, 2))
    pa = np.zeros((nd_tot, 2))
    lo, hi, kk, newton, area, vmk = [], [], [], [], [], []
    ports, gas = [], []
    pq_state = np.full(npq, -1)
    mr = np.zeros((nr_tot, npq))
    md = np.zeros((nd_tot, nr_tot))
    mi = np.zeros((nd_tot, npq))
    mq = np.zeros((nb_tot, npq))
    r0, kq, bl, br = [], [], [], []
    at, n0, b0, r_0 = model.nm, 0, 0, 0
    for c in circuits:
        nd, nb, nr = c.nd, len(c.banks), len(c.res)
        cap[n0:n0 + nd] = c.cap
        lo.append(n0)
        hi.append(n0 + nd)
        kk.append(n0 + c.k)
        newton.append(int(any(g[0] == c.k for g in c.gas)))
        vmk.append(sum(g[1] for g in c.gas if g[0] == c.k))
        ar = np.zeros(2)
        for node, a, side, stroke, v0 in c.ports:
            ar[side] += a
            pa[n0 + node, side] += a
            if stroke:
                sab[n0 + node, side] += a / beta
            ports.append((n0 + node, side, a, float(bool(stroke)), v0))
        area.append(ar)
        for node, vm, pm, n in c.gas:
            gas.append((n0 + node, vm, pm, n))
        pq_state[n0 + c.keep] = at + np.arange(nd - 1)
        pq_state[nd_tot + b0:nd_tot + b0 + nb] = at + nd - 1 + np.arange(nb)
        cols = np.r_[n0:n0 + nd, nd_tot + b0:nd_tot + b0 + nb]
        # the full network's node pressures from the dynamic ones and the flows
        full = np.hstack([c.full_of_dyn, c.full_of_q])
        mr[np.ix_(np.arange(r_0, r_0 + nr), cols)] = c.dp_of_full @ full
        md[np.ix_(np.arange(n0, n0 + nd), np.arange(r_0, r_0 + nr))] = -c.res_inc_dyn
        mi[np.ix_(np.arange(n0, n0 + nd), cols[nd:])] = -c.inc_dyn
        qd = c.bank_dp @ full
        qd[:, nd:] -= np.diag(c.bank_r)
        mq[np.ix_(np.arange(b0, b0 + nb), cols)] = qd / c.bank_l[:, None]
        r0 += list(c.r0)
        kq += list(c.kq)
        bl += list(c.bank_l)
        br += list(c.bank_r)
        at += c.nstates
        n0, b0, r_0 = n0 + nd, b0 + nb, r_0 + nr
    port = np.array(ports, dtype=float).reshape(-1, 5)
    gasa = np.array(sorted(gas), dtype=float).reshape(-1, 4)
    nu = model.ninputs
    if nu not in (4, 5):  # pragma: no cover - the model has 4 or 5 inputs
        raise AssertionError("the kernels take 4 or 5 inputs")
    bay, deay, dpay = np.zeros(model.nm), np.zeros(4), np.zeros(len(rows_pow))
    load = np.zeros((3, 4))
    if nu == 5:
        bay, deay, dpay = model.bu[:, 4], model.du[rows_ee, 4], model.du[rows_pow, 4]
        ld = model.loads
        if ld.mass.shape != (4, 4) or np.any(ld.mass != np.diag(np.diag(ld.mass))) or \
                np.any(ld.stiffness != np.diag(np.diag(ld.stiffness))):  # pragma: no cover
            raise AssertionError("the half-car's body loads add diagonal dM and dK")
        load = np.array([ld.forcing[:, 0], np.diag(ld.mass), np.diag(ld.stiffness)])
    out = dict(
        am=model.am, bm=model.bm[:, :6], cee=model.cm[rows_ee], dee=model.dm[rows_ee][:, :4],
        cpow=model.cm[rows_pow], dpow=model.dm[rows_pow][:, :4], corner=corner,
        body=np.array([v.body.mass, v.body.roll_inertia]), bay=bay, deay=deay, dpay=dpay,
        load=load, beta=np.array([beta]),
        units=model.units, cap=cap, sab=sab, pa=pa, circ_area=np.array(area).reshape(-1, 2),
        circ_vm=np.array(vmk), port_a=port[:, 2], port_stroke=port[:, 3], port_v0=port[:, 4],
        gas_vm=gasa[:, 1], gas_pm=gasa[:, 2], gas_n=gasa[:, 3],
        r0=np.array(r0), kq=np.array(kq), bank_l=np.array(bl), bank_r=np.array(br),
        dims=np.array([model.nm, model.nstates, nd_tot, npq, nr_tot, len(circuits),
                       len(port), len(gasa), nu]),
        circ_lo=lo, circ_hi=hi, circ_k=kk, circ_newton=newton,
        port_node=port[:, 0], port_side=port[:, 1], gas_node=gasa[:, 0],
        gas_ptr=np.searchsorted(gasa[:, 0], np.arange(nd_tot + 1)),
        node_circ=np.repeat(np.arange(len(circuits)), [c.nd for c in circuits]),
        pq_state=pq_state)
    for name, m in (("mr", mr), ("md", md), ("mi", mi), ("mq", mq)):
        out[name + "_r"], out[name + "_c"], out[name + "_v"] = _triplets(m)
    out = {k: np.asarray(a, dtype=np.int64 if k in _INT else np.float64) for k, a in out.items()}
    return out


def _pack(arrays: dict):
    """(F, I, work size) of the named arrays."""
    dims = arrays["dims"]
    nm, ns, nd, npq, nr, nc = (int(x) for x in dims[:6])
    work = dict(pq=npq, ddp=nd, d2=nd, dde=2 * nd, dpr=nr, qr=nr, dq=nr, infl=nd, force=2,
                eed=4, lin=nd, pk=nc, ypow=8, dpq=npq * ns, ddpr=nr * ns, dinfl=nd * ns,
                dforce=2 * ns)
    fl = [np.ravel(np.asarray(arrays[k], dtype=np.float64)) for k in _FLOAT]
    it = [np.ravel(np.asarray(arrays[k], dtype=np.int64)) for k in _INT]
    f_off = np.concatenate([[0], np.cumsum([a.size for a in fl])])
    i_off = _HEAD + np.concatenate([[0], np.cumsum([a.size for a in it])])
    w_off = np.concatenate([[0], np.cumsum([work[k] for k in _WORK])])
    head = np.concatenate([f_off, i_off, w_off]).astype(np.int64)
    assert head.size == _HEAD
    F = np.ascontiguousarray(np.concatenate(fl + [np.zeros(1)]))
    I = np.ascontiguousarray(np.concatenate([head] + it))  # noqa: E741
    return F, I, int(w_off[-1])


# ----------------------------------------------------------------- kernels
# Reassociation and fused multiply-adds let the compiler vectorise the dot
# products (the results move by rounding only; no flag that assumes finite
# values: the kernels test for NaN and infinity).  Division by zero gives
# inf or NaN (numpy's error model), caught by those tests, instead of raising.
_FASTMATH = {"reassoc", "contract"}
_JIT = dict(cache=True, error_model="numpy", fastmath=_FASTMATH)


# The offsets of the fields (inlined: the kernels read them into locals).
@nb.njit(**_JIT, inline="always")
def _fo(I, k):  # noqa: E741
    return I[k]


@nb.njit(**_JIT, inline="always")
def _io(I, k):  # noqa: E741
    return I[_I0 + k]


@nb.njit(**_JIT, inline="always")
def _wo(I, k):  # noqa: E741
    return I[_W0 + k]


@nb.njit(**_JIT, inline="always")
def _dims(I):  # noqa: E741
    o = I[_I0 + I_DIMS]
    return I[o], I[o + 1], I[o + 2], I[o + 3], I[o + 4], I[o + 5], I[o + 6], I[o + 7]


@nb.njit(**_JIT, inline="always")
def _nu(I):  # noqa: E741
    """The number of inputs: 4 (the road) or 5 (and a_y)."""
    return I[I[_I0 + I_DIMS] + 8]


@nb.njit(**_JIT, inline="always")
def _rows_times(I, F, W, kr, kc, kv, wscale, wdst, wsrc, ns):  # noqa: E741
    """W[dst] += M W[src] for the sparse triplets (kr, kc, kv) of M, rows of
    ``ns`` (the Jacobian's columns); with ``wscale`` >= 0 each entry of M is
    scaled by W[wscale + its column] (e.g. a resistor's dQ/d Delta p)."""
    o_r, o_c, o_v = _io(I, kr), _io(I, kc), _fo(I, kv)
    for t in range(o_c - o_r):
        r, c = I[o_r + t], I[o_c + t]
        v = F[o_v + t] * (W[wscale + c] if wscale >= 0 else 1.0)
        for j in range(ns):
            W[wdst + r * ns + j] += v * W[wsrc + c * ns + j]


@nb.njit(**_JIT, inline="always")
def _gas(F, I, n, pn):  # noqa: E741
    """(nu, d nu/dp, d2 nu/dp2, ok) of the gas springs at node ``n`` at pressure
    ``pn`` [Pa]: nu = V_m - V the fluid volume they took in; not ok at vacuum."""
    optr = _io(I, I_GAS_PTR)
    ovm, opm, on = _fo(I, F_GAS_VM), _fo(I, F_GAS_PM), _fo(I, F_GAS_N)
    nu = 0.0
    dnu = 0.0
    d2 = 0.0
    for g in range(I[optr + n], I[optr + n + 1]):
        vm, pm, gn = F[ovm + g], F[opm + g], F[on + g]
        big = pm + pn
        if not big > 0.0:
            return nu, dnu, d2, False
        vg = vm * (pm / big) ** (1.0 / gn)
        dn = vg / (gn * big)
        nu += vm - vg
        dnu += dn
        d2 -= dn * (1.0 + 1.0 / gn) / big
    return nu, dnu, d2, True


@nb.njit(**_JIT)
def _pressures(F, I, W, x, u):  # noqa: E741
    """Fill pq (physical), eed = (e_l, e_r, edot_l, edot_r) and the node
    derivatives ddp, d2, dde in ``W``, solving each circuit's eliminated
    pressure from volume conservation (Newton from pk, the last solution, when
    that node holds gas; the root is unique, so the start only changes the
    rounding).  False if a gas pressure is at vacuum, a chamber volume is not
    positive or the solve does not converge."""
    nm, ns, nd, npq, nr, nc, npt, ng = _dims(I)
    ocee, odee = _fo(I, F_CEE), _fo(I, F_DEE)
    weed = _wo(I, W_EED)
    for s in range(4):
        a = 0.0
        for j in range(nm):
            a += F[ocee + s * nm + j] * x[j]
        for j in range(4):
            a += F[odee + s * 4 + j] * u[j]
        W[weed + s] = a
    if _nu(I) > 4:
        odeay = _fo(I, F_DEAY)
        for s in range(4):
            W[weed + s] += F[odeay + s] * u[4]
    e0, e1 = W[weed], W[weed + 1]
    beta = F[_fo(I, F_BETA)]
    # delta_n = lin_n p_n + nu_n(p_n), lin the capacitance and the stroke chambers
    wlin, ocap = _wo(I, W_LIN), _fo(I, F_CAP)
    for n in range(nd):
        W[wlin + n] = F[ocap + n]
    opn, ops = _io(I, I_PORT_NODE), _io(I, I_PORT_SIDE)
    opa, opst, opv = _fo(I, F_PORT_A), _fo(I, F_PORT_STROKE), _fo(I, F_PORT_V0)
    for i in range(npt):
        if F[opst + i] != 0.0:
            e = e0 if I[ops + i] == 0 else e1
            W[wlin + I[opn + i]] += (F[opv + i] + F[opa + i] * e) / beta
    wpq, ost, ou = _wo(I, W_PQ), _io(I, I_PQ_STATE), _fo(I, F_UNITS)
    for i in range(npq):
        s = I[ost + i]
        W[wpq + i] = x[s] * F[ou + s] if s >= 0 else 0.0
    wddp, wd2, wdde, wpk = _wo(I, W_DDP), _wo(I, W_D2), _wo(I, W_DDE), _wo(I, W_PK)
    optr = _io(I, I_GAS_PTR)
    olo, ohi, ok_, onew = (_io(I, I_CIRC_LO), _io(I, I_CIRC_HI), _io(I, I_CIRC_K),
                           _io(I, I_CIRC_NEWTON))
    oar, ovmk, opm = _fo(I, F_CIRC_AREA), _fo(I, F_CIRC_VM), _fo(I, F_GAS_PM)
    ok = True
    for c in range(nc):
        k = I[ok_ + c]
        rest = 0.0
        for n in range(I[olo + c], I[ohi + c]):
            if n != k:
                rest += W[wlin + n] * W[wpq + n]
                if I[optr + n + 1] > I[optr + n]:
                    nu, dnu, d2, okn = _gas(F, I, n, W[wpq + n])
                    ok = ok and okn
                    rest += nu
                    W[wddp + n] = W[wlin + n] + dnu
                    W[wd2 + n] = d2
        target = -rest - F[oar + 2 * c] * e0 - F[oar + 2 * c + 1] * e1
        lk = W[wlin + k]
        if I[onew + c] == 0:
            W[wpq + k] = target / lk    # the model's one Newton step from 0
            continue
        pk = W[wpk + c]
        converged = False
        for _ in range(60):
            nu, dnu, d2, okk = _gas(F, I, k, pk)
            if not okk:
                return False
            ddk = lk + dnu
            dk = lk * pk + nu
            step = (dk - target) / ddk
            new = pk - step
            # keep the iterate above vacuum (the model would stop with an error)
            for g in range(I[optr + k], I[optr + k + 1]):
                if not F[opm + g] + new > 0.0:
                    new = 0.5 * (pk - F[opm + g])
            # the model's test, or the step at the rounding noise of the volumes
            # (V_m - V_gas cancels: there the model runs all its 60 iterations),
            # or Newton's own error estimate after this step, |d2| step^2 / 2 ddp,
            # a hundredth of the test while the step is small against the gas pressure
            tol = max(1e-13 * (abs(new) + 1e-3),
                      16 * 2.2e-16 * (abs(dk) + abs(target) + F[ovmk + c]) / ddk)
            small = abs(step) <= 1e-3 * (abs(new) + F[opm + I[optr + k]])
            if abs(step) <= tol or (small and 50 * abs(d2) * step * step <= tol * ddk):
                converged = True
                # d delta/dp at the new point to first order (its error ~ step^2)
                W[wddp + k] = ddk - d2 * (pk - new)
                W[wd2 + k] = d2
                pk = new
                break
            pk = new
        ok = ok and converged
        W[wpq + k] = pk
        W[wpk + c] = pk
    osab = _fo(I, F_SAB)
    for n in range(nd):
        # (nodes with gas have theirs: the kept ones above, the eliminated by Newton)
        if I[optr + n + 1] == I[optr + n]:
            W[wddp + n] = W[wlin + n]
            W[wd2 + n] = 0.0
        ok = ok and W[wddp + n] > 0.0
        W[wdde + 2 * n] = F[osab + 2 * n] * W[wpq + n]
        W[wdde + 2 * n + 1] = F[osab + 2 * n + 1] * W[wpq + n]
    return ok


@nb.njit(**_JIT, inline="always")
def _flows(F, I, W):  # noqa: E741
    """Resistor pressure drops and flows (orifice law), node inflows, from pq."""
    nm, ns, nd, npq, nr, nc, npt, ng = _dims(I)
    wpq, wdpr, wqr, wdq, winf = (_wo(I, W_PQ), _wo(I, W_DPR), _wo(I, W_QR), _wo(I, W_DQ),
                                 _wo(I, W_INFL))
    for r in range(nr):
        W[wdpr + r] = 0.0
    _rows_times(I, F, W, I_MR_R, I_MR_C, F_MR_V, -1, wdpr, wpq, 1)
    or0, okq = _fo(I, F_R0), _fo(I, F_KQ)
    for r in range(nr):
        r0, dp = F[or0 + r], W[wdpr + r]
        root = math.sqrt(r0 * r0 + 4.0 * F[okq + r] * abs(dp))
        W[wqr + r] = 2.0 * dp / (r0 + root)
        W[wdq + r] = 1.0 / root        # dQ/d(Delta p) = 1 / (R0 + 2 K |Q|)
    for n in range(nd):
        W[winf + n] = 0.0
    _rows_times(I, F, W, I_MD_R, I_MD_C, F_MD_V, -1, winf, wqr, 1)
    _rows_times(I, F, W, I_MI_R, I_MI_C, F_MI_V, -1, winf, wpq, 1)


@nb.njit(**_JIT, inline="always")
def _forces(F, I, W):  # noqa: E741
    """Strut forces [N] from the chamber pressures (a (p + p^2 / 2 beta) for a
    stroke-dependent chamber)."""
    nm, ns, nd, npq, nr, nc, npt, ng = _dims(I)
    beta = F[_fo(I, F_BETA)]
    wf, wpq = _wo(I, W_FORCE), _wo(I, W_PQ)
    opn, ops = _io(I, I_PORT_NODE), _io(I, I_PORT_SIDE)
    opa, opst = _fo(I, F_PORT_A), _fo(I, F_PORT_STROKE)
    W[wf] = 0.0
    W[wf + 1] = 0.0
    for i in range(npt):
        p = W[wpq + I[opn + i]]
        corr = p * p / (2.0 * beta) if F[opst + i] != 0.0 else 0.0
        W[wf + I[ops + i]] += F[opa + i] * (p + corr)


@nb.njit(**_JIT)
def _rhs(F, I, W, x, u, f):  # noqa: E741
    """f(x, u) into ``f`` (state units); False if the state is outside the model."""
    nm, ns, nd, npq, nr, nc, npt, ng = _dims(I)
    if not _pressures(F, I, W, x, u):
        return False
    _flows(F, I, W)
    _forces(F, I, W)
    weed, winf, wdde, wddp, wpq = (_wo(I, W_EED), _wo(I, W_INFL), _wo(I, W_DDE),
                                   _wo(I, W_DDP), _wo(I, W_PQ))
    ed0, ed1 = W[weed + 2], W[weed + 3]
    ost, ou, opa = _io(I, I_PQ_STATE), _fo(I, F_UNITS), _fo(I, F_PA)
    # kept node pressures: ddp p' = inflow - (a + d delta/de) e'
    for n in range(nd):
        s = I[ost + n]
        if s >= 0:
            numer = W[winf + n] - (F[opa + 2 * n] + W[wdde + 2 * n]) * ed0 \
                - (F[opa + 2 * n + 1] + W[wdde + 2 * n + 1]) * ed1
            f[s] = numer / W[wddp + n] / F[ou + s]
    for b in range(nd, npq):
        f[I[ost + b]] = 0.0
    oqr, oqc, oqv = _io(I, I_MQ_R), _io(I, I_MQ_C), _fo(I, F_MQ_V)
    for t in range(oqc - oqr):
        f[I[ost + nd + I[oqr + t]]] += F[oqv + t] * W[wpq + I[oqc + t]]
    for b in range(nd, npq):
        s = I[ost + b]
        f[s] /= F[ou + s]
    oam, obm, wf = _fo(I, F_AM), _fo(I, F_BM), _wo(I, W_FORCE)
    for i in range(nm):
        acc = 0.0
        for j in range(nm):
            acc += F[oam + i * nm + j] * x[j]
        for j in range(4):
            acc += F[obm + i * 6 + j] * u[j]
        f[i] = acc + F[obm + i * 6 + 4] * W[wf] + F[obm + i * 6 + 5] * W[wf + 1]
    if _nu(I) > 4:
        obay = _fo(I, F_BAY)
        for i in range(nm):
            f[i] += F[obay + i] * u[4]
    total = 0.0
    for i in range(ns):
        total += f[i]
    return math.isfinite(total)


@nb.njit(**_JIT)
def _jac(F, I, W, x, u, jx):  # noqa: E741
    """df/dx into ``jx`` (state units); False if the state is outside the model.

    The chain: the states w (physical units) give pq (the eliminated pressure
    through volume conservation: dp_k = -(sum_j ddp_j dp_j + (a + dde) de) /
    ddp_k) and e, e'; pq gives the resistor drops, flows and inflows.
    """
    nm, ns, nd, npq, nr, nc, npt, ng = _dims(I)
    if not _pressures(F, I, W, x, u):
        return False
    _flows(F, I, W)
    weed, winf, wdde, wddp, wd2, wpq, wdq = (
        _wo(I, W_EED), _wo(I, W_INFL), _wo(I, W_DDE), _wo(I, W_DDP), _wo(I, W_D2),
        _wo(I, W_PQ), _wo(I, W_DQ))
    ed0, ed1 = W[weed + 2], W[weed + 3]
    ost, ou, ocee = _io(I, I_PQ_STATE), _fo(I, F_UNITS), _fo(I, F_CEE)
    # d pq / dw (npq, ns)
    wdpq = _wo(I, W_DPQ)
    for i in range(npq * ns):
        W[wdpq + i] = 0.0
    for i in range(npq):
        s = I[ost + i]
        if s >= 0:
            W[wdpq + i * ns + s] = 1.0
    olo, ohi, ok_, oar = _io(I, I_CIRC_LO), _io(I, I_CIRC_HI), _io(I, I_CIRC_K), \
        _fo(I, F_CIRC_AREA)
    for c in range(nc):
        k = I[ok_ + c]
        for n in range(I[olo + c], I[ohi + c]):
            if n != k:
                W[wdpq + k * ns + I[ost + n]] = -W[wddp + n] / W[wddp + k]
        for s in range(2):
            tot = F[oar + 2 * c + s]
            for n in range(I[olo + c], I[ohi + c]):
                tot += W[wdde + 2 * n + s]
            g = -tot / W[wddp + k]
            for j in range(nm):
                W[wdpq + k * ns + j] += g * F[ocee + s * nm + j]
    # resistor drops and inflows
    wddpr = _wo(I, W_DDPR)
    for i in range(nr * ns):
        W[wddpr + i] = 0.0
    _rows_times(I, F, W, I_MR_R, I_MR_C, F_MR_V, -1, wddpr, wdpq, ns)
    wdinf = _wo(I, W_DINFL)
    for i in range(nd * ns):
        W[wdinf + i] = 0.0
    _rows_times(I, F, W, I_MD_R, I_MD_C, F_MD_V, wdq, wdinf, wddpr, ns)
    _rows_times(I, F, W, I_MI_R, I_MI_C, F_MI_V, -1, wdinf, wdpq, ns)
    for i in range(ns):
        for j in range(ns):
            jx[i, j] = 0.0
    # kept nodes: p' = numer / ddp
    opa, osab, oced = _fo(I, F_PA), _fo(I, F_SAB), ocee + 2 * nm
    for n in range(nd):
        s = I[ost + n]
        if s < 0:
            continue
        a0 = F[opa + 2 * n] + W[wdde + 2 * n]
        a1 = F[opa + 2 * n + 1] + W[wdde + 2 * n + 1]
        ddp = W[wddp + n]
        pdot = (W[winf + n] - a0 * ed0 - a1 * ed1) / ddp
        sb0, sb1 = F[osab + 2 * n], F[osab + 2 * n + 1]
        sed = sb0 * ed0 + sb1 * ed1
        d2 = W[wd2 + n]
        for j in range(ns):
            dp = W[wdpq + n * ns + j]
            dnum = W[wdinf + n * ns + j] - sed * dp
            dden = d2 * dp
            if j < nm:
                dnum -= a0 * F[oced + j] + a1 * F[oced + nm + j]
                dden += sb0 * F[ocee + j] + sb1 * F[ocee + nm + j]
            jx[s, j] = (dnum - pdot * dden) / ddp
    # bank flows
    oqr, oqc, oqv = _io(I, I_MQ_R), _io(I, I_MQ_C), _fo(I, F_MQ_V)
    for t in range(oqc - oqr):
        s = I[ost + nd + I[oqr + t]]
        c, v = I[oqc + t], F[oqv + t]
        for j in range(ns):
            jx[s, j] += v * W[wdpq + c * ns + j]
    # strut forces and the mechanics
    beta = F[_fo(I, F_BETA)]
    wdf = _wo(I, W_DFORCE)
    for i in range(2 * ns):
        W[wdf + i] = 0.0
    opn, ops, opa_, opst = _io(I, I_PORT_NODE), _io(I, I_PORT_SIDE), _fo(I, F_PORT_A), \
        _fo(I, F_PORT_STROKE)
    for i in range(npt):
        node = I[opn + i]
        stroke = W[wpq + node] / beta if F[opst + i] != 0.0 else 0.0
        g = F[opa_ + i] * (1.0 + stroke)
        side = I[ops + i]
        for j in range(ns):
            W[wdf + side * ns + j] += g * W[wdpq + node * ns + j]
    oam, obm = _fo(I, F_AM), _fo(I, F_BM)
    for i in range(nm):
        b0, b1 = F[obm + i * 6 + 4], F[obm + i * 6 + 5]
        for j in range(ns):
            jx[i, j] = b0 * W[wdf + j] + b1 * W[wdf + ns + j]
        for j in range(nm):
            jx[i, j] += F[oam + i * nm + j]
    # to state units
    total = 0.0
    for i in range(ns):
        ui = 1.0 / F[ou + i]
        for j in range(ns):
            jx[i, j] *= F[ou + j] * ui
            total += jx[i, j]
    return math.isfinite(total)   # a NaN or an infinity anywhere spreads to the sum


@nb.njit(**_JIT)
def _power(F, I, W, x, u, stored):  # noqa: E741
    """(P_in, P_diss, E_stored) [W, W, J] at (x, u), after :func:`_rhs` at the
    same point (E_stored 0 unless ``stored``), as :meth:`NonlinearModel.power`."""
    nm, ns, nd, npq, nr, nc, npt, ng = _dims(I)
    lateral = _nu(I) > 4
    ocp, odp, wy = _fo(I, F_CPOW), _fo(I, F_DPOW), _wo(I, W_YPOW)
    for r in range(8 if lateral else 6):
        a = 0.0
        for j in range(nm):
            a += F[ocp + r * nm + j] * x[j]
        for j in range(4):
            a += F[odp + r * 4 + j] * u[j]
        if lateral:
            a += F[_fo(I, F_DPAY) + r] * u[4]
        W[wy + r] = a
    oc, weed = _fo(I, F_CORNER), _wo(I, W_EED)
    p_in = 0.0
    diss = 0.0
    energy = 0.0
    for s in range(2):
        kt, ct, ks, cs, mu = (F[oc + s], F[oc + 2 + s], F[oc + 4 + s], F[oc + 6 + s],
                              F[oc + 8 + s])
        rel, rel_d = u[s] - W[wy + s], u[2 + s] - W[wy + 2 + s]
        e, ed, ywd = W[weed + s], W[weed + 2 + s], W[wy + 2 + s]
        p_in += (kt * rel + ct * rel_d) * u[2 + s]
        diss += ct * rel_d * rel_d + cs * ed * ed
        energy += 0.5 * (kt * rel * rel + ks * e * e + mu * ywd * ywd)
    wdpr, wqr, wpq = _wo(I, W_DPR), _wo(I, W_QR), _wo(I, W_PQ)
    for r in range(nr):
        diss += W[wdpr + r] * W[wqr + r]
    obr, obl = _fo(I, F_BANK_R), _fo(I, F_BANK_L)
    for b in range(npq - nd):
        q = W[wpq + nd + b]
        diss += F[obr + b] * q * q
        energy += 0.5 * F[obl + b] * q * q
    # a_y's inertial load Q a_y on the DOFs (rates: ypow rows 2-5; DOFs rows 0, 1, 6, 7)
    # and the loads' roll inertia and gravity stiffness
    if lateral:
        old = _fo(I, F_LOAD)
        for k in range(4):
            rate = W[wy + 2 + k]
            dof = W[wy + (k if k < 2 else 4 + k)]
            p_in += F[old + k] * u[4] * rate
            energy += 0.5 * (F[old + 4 + k] * rate * rate + F[old + 8 + k] * dof * dof)
    if not stored:
        return p_in, diss, 0.0
    ob = _fo(I, F_BODY)
    energy += 0.5 * (F[ob] * W[wy + 4] * W[wy + 4] + F[ob + 1] * W[wy + 5] * W[wy + 5])
    ocap = _fo(I, F_CAP)
    for n in range(nd):
        energy += 0.5 * F[ocap + n] * W[wpq + n] * W[wpq + n]
    beta = F[_fo(I, F_BETA)]
    opn, ops = _io(I, I_PORT_NODE), _io(I, I_PORT_SIDE)
    opa, opst, opv = _fo(I, F_PORT_A), _fo(I, F_PORT_STROKE), _fo(I, F_PORT_V0)
    for i in range(npt):
        if F[opst + i] != 0.0:
            p = W[wpq + I[opn + i]]
            vol = F[opv + i] + F[opa + i] * W[weed + I[ops + i]]
            energy += 0.5 * vol * p * p / beta
    ogn, ovm, opm, on = _io(I, I_GAS_NODE), _fo(I, F_GAS_VM), _fo(I, F_GAS_PM), \
        _fo(I, F_GAS_N)
    for g in range(ng):
        vm, pm, gn = F[ovm + g], F[opm + g], F[on + g]
        big = pm + W[wpq + I[ogn + g]]
        vg = vm * (pm / big) ** (1.0 / gn)
        nu = vm - vg
        if gn == 1.0:
            energy += pm * vm * math.log(vm / vg) - pm * nu
        else:
            energy += (big * vg - pm * vm) / (gn - 1.0) - pm * nu
    return p_in, diss, energy


@nb.njit(**_JIT)
def _many(F, I, W, x, u, what, out):  # noqa: E741
    """Per sample (columns of ``x`` (ns, N), ``u`` (nu, N)): ``what`` 0 the strut
    forces into ``out`` (2, N), 1 (P_in, P_diss, E_stored) into ``out`` (3, N).
    Returns the first sample outside the model, or -1."""
    ns = x.shape[0]
    xi = np.empty(ns)
    nu = u.shape[0]
    ui = np.empty(nu)
    f = np.empty(ns)
    wf = _wo(I, W_FORCE)
    for i in range(x.shape[1]):
        for j in range(ns):
            xi[j] = x[j, i]
        for j in range(nu):
            ui[j] = u[j, i]
        if what == 0:
            if not _pressures(F, I, W, xi, ui):
                return i
            _forces(F, I, W)
            out[0, i] = W[wf]
            out[1, i] = W[wf + 1]
        else:
            if not _rhs(F, I, W, xi, ui, f):
                return i
            p_in, diss, energy = _power(F, I, W, xi, ui, True)
            out[0, i] = p_in
            out[1, i] = diss
            out[2, i] = energy
    return -1


# ------------------------------------------------------------- linear algebra
@nb.njit(**_JIT)
def _invert(a, piv):
    """Invert ``a`` in place (Gauss-Jordan, partial pivoting); False if singular.

    The Newton iteration solves with the same matrix some 100 times per
    factorisation, and a product with the inverse has no chain of dependent
    divisions as the triangular solves have (0.2 against 1.1 us at n = 34).
    """
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        if big == 0.0 or not math.isfinite(big):
            return False
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        d = 1.0 / a[k, k]
        a[k, k] = 1.0
        for j in range(n):
            a[k, j] *= d
        for i in range(n):
            if i != k:
                m = a[i, k]
                if m != 0.0:
                    a[i, k] = 0.0
                    for j in range(n):
                        a[i, j] -= m * a[k, j]
    for k in range(n - 1, -1, -1):
        p = piv[k]
        if p != k:
            for i in range(n):
                tmp = a[i, k]
                a[i, k] = a[i, p]
                a[i, p] = tmp
    return True


@nb.njit(**_JIT, inline="always")
def _update(X, f, dx, base, gh, minv, isc, n):
    """One Newton update of a stage, X += M^-1 (base + gh f - X) with f = f(X)
    given; returns the update's RMS norm scaled by ``isc``."""
    for i in range(n):
        f[i] = base[i] + gh * f[i] - X[i]
    _apply(minv, f, dx)
    acc = 0.0
    for i in range(n):
        X[i] += dx[i]
        r = dx[i] * isc[i]
        acc += r * r
    return math.sqrt(acc / n)


@nb.njit(**_JIT, inline="always")
def _apply(a, b, out):
    """out = a b."""
    n = a.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += a[i, j] * b[j]
        out[i] = acc


# ----------------------------------------------------------------- integrator
@nb.njit(**_JIT)
def _invert_iteration_matrix(jx, gh, m, piv):
    """(I - gh J)^-1 into ``m``."""
    n = jx.shape[0]
    for i in range(n):
        for j in range(n):
            m[i, j] = -gh * jx[i, j]
        m[i, i] += 1.0
    return _invert(m, piv)


# _newton and _stage are inlined into _integrate: a call passing a dozen
# arrays costs as much as the iteration's own loops (35 % of the linear car's
# integration time).
@nb.njit(**_JIT, inline="always")
def _newton(F, I, W, X, base, u, gh, minv, isc, f, dx, eta0, kappa, maxit):  # noqa: E741
    """Solve X = base + gh f(X, u) by simplified Newton with ``minv`` =
    (I - gh J)^-1, from X.  Hairer's test: stop when eta ||dX|| <= kappa, eta =
    theta / (1 - theta) from the contraction theta of the last two corrections
    (at the first, eta0^0.8 from the previous solve); the norm is the RMS of
    dX * isc, isc the inverse tolerance per state.  Returns (status: 0
    converged, 1 diverging or too slow, 2 outside the model; eta; theta
    measured or -1; iterations)."""
    n = X.size
    eta = max(eta0, 1e-16) ** 0.8
    theta = -1.0
    old = 0.0
    for it in range(maxit):
        if not _rhs(F, I, W, X, u, f):
            return 2, eta, theta, it + 1
        norm = _update(X, f, dx, base, gh, minv, isc, n)
        if not math.isfinite(norm):
            return 2, eta, theta, it + 1
        if norm == 0.0:
            return 0, eta, theta, it + 1
        if it > 0:
            theta = norm / old
            if theta >= 0.99:
                return 1, eta, theta, it + 1
            eta = theta / (1.0 - theta)
            # this rate cannot reach the tolerance in the iterations left
            if theta ** (maxit - 1 - it) / (1.0 - theta) * norm > kappa:
                return 1, eta, theta, it + 1
        if eta * norm <= kappa:
            return 0, eta, theta, it + 1
        old = norm
    return 1, eta, theta, maxit


@nb.njit(**_JIT)
def _fresh(F, I, W, x, u, gh, jx, minv, piv, stats):  # noqa: E741
    """J at (x, u) and (I - gh J)^-1; False if either fails."""
    if not _jac(F, I, W, x, u, jx):
        return False
    stats[1] += 1
    stats[3] += 1
    return _invert_iteration_matrix(jx, gh, minv, piv)


@nb.njit(**_JIT, inline="always")
def _stage(F, I, W, X, guess, base, u, h, jx, minv, piv, isc, f, dx, state, stats,  # noqa: E741
           kappa, maxit):
    """One implicit stage X = base + gamma h f(X, u) from ``guess``.

    Simplified Newton with the inverse in hand; if it fails, again with J at
    ``base``; then full Newton (J at every iterate).  ``state`` = [h of the
    inverse, eta, the largest contraction measured since the last Jacobian].
    Returns True on success.
    """
    gamma = 1.0 - 1.0 / math.sqrt(2.0)
    gh = gamma * h
    n = X.size
    if state[0] != h:
        stats[3] += 1
        if not _invert_iteration_matrix(jx, gh, minv, piv):
            return False
        state[0] = h
    for attempt in range(2):
        X[:] = guess
        status, eta, theta, its = _newton(F, I, W, X, base, u, gh, minv, isc, f, dx,
                                          state[1], kappa, maxit)
        stats[0] += its
        stats[2] += its
        if status == 0:
            state[1] = eta
            state[2] = max(state[2], theta)
            stats[4] = max(stats[4], its)
            stats[5 + min(its, 5) - 1] += 1
            return True
        state[1] = 1.0
        state[2] = 0.0
        if attempt == 0 and not _fresh(F, I, W, base, u, gh, jx, minv, piv, stats):
            break
    # full Newton
    X[:] = guess
    for it in range(4 * maxit):
        if not _fresh(F, I, W, X, u, gh, jx, minv, piv, stats) or not _rhs(F, I, W, X, u, f):
            break
        stats[0] += 1
        stats[2] += 1
        if _update(X, f, dx, base, gh, minv, isc, n) <= 0.1 * kappa:
            stats[4] = max(stats[4], it + 1)
            stats[9] += 1
            state[0] = h
            return True
    state[0] = -1.0
    return False


@nb.njit(**_JIT, inline="always")
def _stage_power(F, I, W, X, guess, base, u, h, jx, minv, piv, isc, f, dx, state,  # noqa: E741
                 stats, kappa, maxit, energy):
    """:func:`_stage`, then (with ``energy``) the road's power and the
    dissipation at its solution X: (solved, p, q); p = q = 0 without energy."""
    if not _stage(F, I, W, X, guess, base, u, h, jx, minv, piv, isc, f, dx, state, stats,
                  kappa, maxit):
        return False, 0.0, 0.0
    if not energy:
        return True, 0.0, 0.0
    _rhs(F, I, W, X, u, f)
    p, q, _ = _power(F, I, W, X, u, False)
    return True, p, q


@nb.njit(**_JIT)
def _integrate(F, I, x0, hs, u0, u1, u2, out_at, rtol, atol, energy, theta_refresh,  # noqa: E741
               kappa, maxit, predictor, nwork, xs, ws, xlast, stats):
    """Integrate over the steps ``hs`` [s] (inputs ``u1[:, i]`` at the first
    stage, t_i + gamma h_i, and ``u2[:, i]`` at the step end, its left limit at
    a breakpoint); store the state at the ends with ``out_at[i + 1] >= 0`` in
    that column of ``xs`` (and the road's work and the dissipation in ``ws``
    with ``energy``, by the method's own quadrature: h ((1 - gamma) P(X_1) +
    gamma P(X_2))).  ``stats`` = [f evaluations, Jacobians, Newton iterations,
    inversions, most iterations of a stage, stages by iterations 1..5+].  The
    last state reached goes to ``xlast``.  Returns the index of a failing step
    or -1."""
    gamma = 1.0 - 1.0 / math.sqrt(2.0)
    n = x0.size
    W = np.zeros(nwork)
    x = x0.copy()
    xold = x0.copy()
    X1 = np.empty(n)
    X2 = np.empty(n)
    guess = np.empty(n)
    base = np.empty(n)
    K = np.empty(n)
    f = np.empty(n)
    dx = np.empty(n)
    isc = np.empty(n)
    nu = u0.size
    ua = np.empty(nu)
    ub = np.empty(nu)
    jx = np.empty((n, n))
    minv = np.empty((n, n))
    piv = np.empty(n, dtype=np.int64)
    state = np.array([-1.0, 1.0, 0.0])
    for j in range(nu):
        ua[j] = u0[j]
    xlast[:] = x
    if not _rhs(F, I, W, x, ua, K) or not _jac(F, I, W, x, ua, jx):
        return 0
    stats[0] += 1
    stats[1] += 1
    work_in = 0.0
    work_diss = 0.0
    hold = 0.0
    if out_at[0] >= 0:
        xs[:, out_at[0]] = x
    for i in range(hs.size):
        h = hs[i]
        for j in range(nu):
            ua[j] = u1[j, i]
            ub[j] = u2[j, i]
        # quadratic through x_{n-1}, x_n with slope K at x_n (after a first step)
        c2 = gamma * gamma * h * h / (hold * hold) if predictor and hold > 0.0 else 0.0
        for j in range(n):
            isc[j] = 1.0 / (atol + rtol * abs(x[j]))
            base[j] = x[j]
            guess[j] = x[j] + gamma * h * K[j] + c2 * (xold[j] - x[j] + hold * K[j])
        ok, p1, q1 = _stage_power(F, I, W, X1, guess, base, ua, h, jx, minv, piv, isc, f, dx,
                                  state, stats, kappa, maxit, energy)
        if not ok:
            xlast[:] = x
            return i
        for j in range(n):
            k1 = (X1[j] - x[j]) / (gamma * h)
            base[j] = x[j] + (1.0 - gamma) * h * k1
            if predictor:
                guess[j] = x[j] + h * K[j] + (k1 - K[j]) * h / (2.0 * gamma)
            else:
                guess[j] = x[j] + h * k1
        ok, p2, q2 = _stage_power(F, I, W, X2, guess, base, ub, h, jx, minv, piv, isc, f, dx,
                                  state, stats, kappa, maxit, energy)
        if not ok:
            xlast[:] = x
            return i
        if energy:
            work_in += h * ((1.0 - gamma) * p1 + gamma * p2)
            work_diss += h * ((1.0 - gamma) * q1 + gamma * q2)
        for j in range(n):
            # the stage derivative from the stage equation, not f(X2): f would
            # amplify the Newton error by the stiffness
            K[j] = (X2[j] - base[j]) / (gamma * h)
            xold[j] = x[j]
            x[j] = X2[j]
        hold = h
        k = out_at[i + 1]
        if k >= 0:
            for j in range(n):
                xs[j, k] = x[j]
            ws[0, k] = work_in
            ws[1, k] = work_diss
        # the iteration slowed down: a fresh Jacobian at the new point
        if state[2] > theta_refresh:
            if not _fresh(F, I, W, x, ub, gamma * h, jx, minv, piv, stats):
                xlast[:] = x
                return i
            state[0] = h
            state[2] = 0.0
    xlast[:] = x
    return -1


# ------------------------------------------------------------------ Python side
class FastModel:
    """A :class:`NonlinearModel` compiled to flat arrays for the numba kernels.

    Parameters
    ----------
    model : NonlinearModel

    Attributes
    ----------
    arrays : dict
        The named arrays (physical units; ``units`` converts to the model's
        state units), as packed into the kernels' buffers.
    nstates : int
    ninputs : int
        The model's inputs: 4 (the road) or 5 (and a_y, a lateral model).
    """

    def __init__(self, model: NonlinearModel):
        if not isinstance(model, NonlinearModel):
            raise ParameterError("model", model, "must be a hisride.nonlinear.NonlinearModel")
        self.nstates, self.nm, self.ninputs = model.nstates, model.nm, model.ninputs
        self._cm, self._dm, self._du = model.cm, model.dm, model.du
        self.arrays = _arrays(model)
        self._F, self._I, self._nwork = _pack(self.arrays)
        self._W = np.zeros(self._nwork)

    def _xu(self, x, u):
        x = np.ascontiguousarray(x, dtype=float)
        u = np.ascontiguousarray(u, dtype=float)
        if x.shape != (self.nstates,) or u.shape != (self.ninputs,):
            raise ParameterError("x, u", (x.shape, u.shape),
                                 f"must have shapes ({self.nstates},) and ({self.ninputs},)")
        # the gas Newton starts from 0 as the model's: a result independent of history
        self._W[:] = 0.0
        return x, u

    def rhs(self, x, u) -> np.ndarray:
        """f(x, u) in the state units of :attr:`NonlinearModel.state_labels`.

        Raises
        ------
        ModelError
            Outside the model: a gas pressure at vacuum, a chamber volume not
            positive (the stroke beyond the chamber).
        """
        x, u = self._xu(x, u)
        f = np.empty_like(x)
        if not _rhs(self._F, self._I, self._W, x, u, f):
            raise ModelError("the state is outside the nonlinear model (a gas pressure at "
                             "vacuum or a chamber volume exhausted by the stroke)")
        return f

    def jacobian(self, x, u) -> np.ndarray:
        """df/dx at (x, u), state units (:class:`ModelError` as :meth:`rhs`)."""
        x, u = self._xu(x, u)
        jx = np.empty((x.size, x.size))
        if not _jac(self._F, self._I, self._W, x, u, jx):
            raise ModelError("the state is outside the nonlinear model (a gas pressure at "
                             "vacuum or a chamber volume exhausted by the stroke)")
        return jx

    def _per_sample(self, x, u, what, width):
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        if x.ndim != 2 or x.shape[0] != self.nstates or u.shape != (self.ninputs, x.shape[1]):
            raise ParameterError("x, u", (x.shape, u.shape),
                                 f"must have shapes ({self.nstates}, N) and ({self.ninputs}, N)")
        out = np.empty((width, x.shape[1]))
        self._W[:] = 0.0
        bad = _many(self._F, self._I, self._W, np.ascontiguousarray(x), np.ascontiguousarray(u),
                    what, out)
        if bad >= 0:
            raise ModelError(f"sample {bad}: the state is outside the nonlinear model (a gas "
                             "pressure at vacuum or a chamber volume exhausted by the stroke)")
        return out

    def forces(self, x, u) -> np.ndarray:
        """Strut forces (2, N) [N] at the columns of ``x`` (nstates, N) and ``u``
        (ninputs, N)."""
        return self._per_sample(x, u, 0, 2)

    def outputs(self, x, u) -> np.ndarray:
        """The mechanical outputs (nouts, N) (:attr:`NonlinearModel.mech_outputs`) at
        the columns of ``x`` and ``u``, as :meth:`NonlinearModel.outputs` (linear in
        the mechanical states, the inputs and the strut forces)."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        force = self.forces(x, u)
        return self._cm @ x[:self.nm] + self._du @ u + self._dm[:, 4:6] @ force

    def power(self, x, u) -> np.ndarray:
        """(P_in, P_diss, E_stored) (3, N) [W, W, J] at the columns of ``x`` and
        ``u``, as :meth:`NonlinearModel.power`."""
        return self._per_sample(x, u, 1, 3)

    def limits(self, x, u) -> dict:
        """How near (x, u) is to the edges of the model: ``chamber_fraction``,
        the smallest stroke-dependent chamber volume over its static volume
        (<= 0: the stroke has emptied it), and ``gas_pressure_pa``, the lowest
        absolute gas pressure [Pa] (<= 0: vacuum); None where the car has no
        such element.  Computed as far as the state allows."""
        x, u = self._xu(x, u)
        _pressures(self._F, self._I, self._W, x, u)
        a = self.arrays
        e = self._W[self._I[_W0 + W_EED]:][:2]
        pq = self._W[self._I[_W0 + W_PQ]:][:self._I[self._I[_I0 + I_DIMS] + 3]]
        stroke = a["port_stroke"] != 0
        frac = (a["port_v0"] + a["port_a"] * e[a["port_side"]]) / a["port_v0"]
        gas = a["gas_pm"] + pq[a["gas_node"]]
        return {"chamber_fraction": float(frac[stroke].min()) if stroke.any() else None,
                "gas_pressure_pa": float(gas.min()) if gas.size else None}


_COMPILED: "weakref.WeakKeyDictionary[NonlinearModel, FastModel]" = weakref.WeakKeyDictionary()


def compile_model(model: NonlinearModel) -> FastModel:
    """The :class:`FastModel` of ``model``, built once per model (kept while the
    model lives)."""
    fast = _COMPILED.get(model)
    if fast is None:
        fast = _COMPILED[model] = FastModel(model)
    return fast


def integrate(fast: FastModel, x0, hs, u0, u1, u2, out_at, nout, rtol=1e-5, atol=1e-8,
              energy=False, theta_refresh=0.3, kappa=1.0, maxit=8, predictor=True):
    """Integrate with the two-stage SDIRK method over the steps ``hs``.

    Parameters
    ----------
    fast : FastModel
    x0 : ndarray (nstates,)
        State at the start (state units).
    hs : ndarray (N,)
        Step sizes [s]; equal steps should be bit-equal ((I - gamma h J)^-1
        is kept while h stays the same).
    u0 : ndarray (ninputs,)
        Input at the start [m, m, m/s, m/s (, m/s^2)]: :attr:`FastModel.ninputs`
        rows, the model's :attr:`~NonlinearModel.input_labels`.
    u1, u2 : ndarray (ninputs, N)
        Inputs at the first stage (t_i + gamma h_i) and at the end of each step
        (its left limit where the input jumps).
    out_at : ndarray (N + 1,) of int
        Output row of each step boundary, -1 for none.
    nout : int
        Number of output rows.
    rtol, atol : float
        Newton tolerance: the iteration stops when its estimated error is
        below ``atol + rtol |x|`` (RMS over the states, state units).
    energy : bool
        Accumulate the road's work and the dissipation.
    theta_refresh : float
        Re-evaluate the Jacobian after a step whose Newton contraction
        theta exceeded this.
    kappa : float
        Newton stopping factor (multiplies the tolerance).
    maxit : int
        Newton iterations per attempt.
    predictor : bool
        Start the Newton iterations from quadratic extrapolations (of the last
        step and the stage derivatives) instead of linear ones.

    Returns
    -------
    xs : ndarray (nstates, nout)
    ws : ndarray (2, nout)
        Work in and dissipated [J] since the start.
    xlast : ndarray (nstates,)
        The last state reached: at the end, or at the start of the failing step.
    info : dict
        ``nfev``, ``njev``, ``newton_iterations``, ``inversions`` (of
        I - gamma h J), ``max_stage_iterations``, ``stages_by_iterations``
        (how many stages took 1, 2, 3, 4, 5 or more iterations).
    failed : int
        Index of the failing step, or -1.
    """
    hs = np.ascontiguousarray(hs, dtype=float)
    u0, u1, u2 = (np.ascontiguousarray(a, dtype=float) for a in (u0, u1, u2))
    nu = fast.ninputs
    if u0.shape != (nu,) or u1.shape != (nu, hs.size) or u2.shape != (nu, hs.size) or \
            np.shape(x0) != (fast.nstates,) or np.shape(out_at) != (hs.size + 1,):
        raise ParameterError("x0, u0, u1, u2, out_at",
                             (np.shape(x0), u0.shape, u1.shape, u2.shape, np.shape(out_at)),
                             f"must have shapes ({fast.nstates},), ({nu},), ({nu}, N), "
                             f"({nu}, N) and (N + 1,) for N = {hs.size} steps")
    xs = np.zeros((fast.nstates, nout))
    ws = np.zeros((2, nout))
    xlast = np.zeros(fast.nstates)
    stats = np.zeros(10, dtype=np.int64)
    failed = _integrate(fast._F, fast._I, np.ascontiguousarray(x0, dtype=float),
                        np.ascontiguousarray(hs, dtype=float),
                        np.ascontiguousarray(u0, dtype=float),
                        np.ascontiguousarray(u1, dtype=float),
                        np.ascontiguousarray(u2, dtype=float),
                        np.ascontiguousarray(out_at, dtype=np.int64), float(rtol), float(atol),
                        bool(energy), float(theta_refresh), float(kappa), int(maxit),
                        bool(predictor), fast._nwork, xs, ws, xlast, stats)
    info = dict(zip(("nfev", "njev", "newton_iterations", "inversions",
                     "max_stage_iterations"), (int(s) for s in stats)))
    info["stages_by_iterations"] = stats[5:].tolist()
    return xs, ws, xlast, info, int(failed)


def warm_up(fast: FastModel) -> None:
    """Compile (or load from numba's cache) every kernel a simulation calls:
    one step of :func:`integrate` with energy, the per-sample kernels."""
    n = fast.nstates
    u = np.zeros((fast.ninputs, 1))
    integrate(fast, np.zeros(n), np.array([1e-4]), np.zeros(fast.ninputs), u, u,
              np.array([0, 1]), 2, energy=True)
    fast.power(np.zeros((n, 1)), u)
    fast.forces(np.zeros((n, 1)), u)
