"""The half-car ride table of many designs at once (issue 13, item 1).

:func:`evaluate` takes a base :class:`~hisride.Vehicle`, the sweep's dotted
paths (:mod:`hisride.sweep.paths`, ``[*]`` allowed) and a matrix of values,
one row per design, and returns the RMS of the requested outputs at each
speed plus the static roll and bounce stiffness of every design, with a
per-row error estimate and, for a design that cannot be evaluated, a
one-line reason instead of an exception.

Method
------
The exact frequency-domain model of :mod:`hisride.vehicle` (the transfer
matrices of :mod:`hisride.hydraulics.elements`, the road spectra, coherence
and ISO 2631-1 weightings of :func:`hisride.rms_quadrature`) on a frequency
grid shared by the batch, as numpy arithmetic over (frequencies x designs)
arrays -- no Python loop per design or per frequency:

* **Coordinates.**  In q = [w_s, y, w_a, theta] (w_s, w_a the in- and
  anti-phase wheel motions) the strut forces depend only on the extensions
  e_s = y - w_s and e_a = b theta - w_a, so the suspension (springs, dampers
  and the HIS, K_his = sum W^T [s Z] W) is a 2x2 stiffness K_e(s) in
  (e_s, e_a).  A mirror-symmetric design has K_e diagonal and equal corners:
  two 2x2 solves in closed form (tyre forces and deflections without the
  low-frequency cancellation of 1 - T).  Any other design (asymmetric base,
  or a path that changes one side only) takes the general path: the 4x4
  complex symmetric solve by 2x2 block elimination.  The path is chosen row
  by row.
* **Circuits.**  A circuit's port impedance needs (a, c, d) of its chain
  T = [[a, b], [c, d]] (det T = 1): s Z = (s / c) [[a, 1], [1, d]].  T e0 and,
  unless the chain is a palindrome (then d = a), T e1 are evaluated right to
  left on column vectors; consecutive elements no path varies (valves,
  pipes, branches, the chambers' compressibility) are first multiplied into
  one transfer matrix per frequency; identical circuits (the two of a
  symmetric car under a ``[*]`` path) are computed once.
* **Road.**  The tracks are split into the uncorrelated in-phase and
  anti-phase inputs (one-sided PSDs G (1 +- gamma) / 2,
  :func:`hisride.road.track_psds`): a response PSD is |h_s|^2 G_s + |h_a|^2 G_a,
  and every speed and weighting is a weight vector on the same responses (the
  FRFs do not depend on speed).  Quadrature weights x road x |W|^2 are one
  table per panel; a panel's sums are one small matrix product.
* **Quadrature.**  Gauss-Kronrod 7/15 panels: one linear panel on
  [0, ``_F_LOG``] Hz, then panels of ``_DU`` in ln f (0-20 Hz: 5 panels, 75
  nodes, where a mode's peak has a width ~zeta whatever its frequency).  A
  row's value is its K15 sum, its error estimate the nested sum of
  |K15 - G7| over its panels (conservative: that is G7's error; the reported
  values are typically 10-100 times closer to ``rms_quadrature`` than the
  estimate).  A row whose estimate exceeds ``rtol`` (relative, on the RMS) is
  refined **on its own**: its worst panels (largest shares of the error
  budget first, until the rest fits in half of it) are bisected, every such
  (design, panel) pair of the batch evaluated together, one dense block per
  distinct panel, until the row meets ``rtol`` or gives up (``_MAX_ROUNDS``,
  ``_MAX_PANELS``: then an error row).  Lightly damped designs (roll zeta
  ~ 0.01 inside the usual valve ranges) are resolved, never silently wrong.
  The base grid depends only on the band and the refinement only on the row,
  so a row's result does not depend on the other rows of the batch or on
  ``chunk`` (to rounding).
* **Memory.**  A chunk is ~``_CHUNK_NODES`` (frequency, design) points; its
  temporaries live in a reused workspace (numpy temporaries of this size
  would be mmapped and page-faulted on every operation), so the working set
  stays the same however many designs an evaluate call gets.

Which paths are batched how
---------------------------
Every numeric field of a half-car file is batched (no per-design Python):

* masses, roll inertia, half spacing, tyres, springs, dampers, valve
  resistances (an orifice valve's ``laminar_resistance``: its linearisation),
  accumulator gas volume or precharge, pressure, polytropic index, chamber
  volumes, bore and rod: plain arithmetic per (frequency, design);
* pipe length, the fluid's density and bulk modulus: one complex exponential
  per (frequency, design) and pipe;
* pipe diameter and the fluid's viscosity: the laminar friction factor is no
  longer frequency-only; its square root is read from a cubic-Hermite table
  over ln of the Womersley number (within ~1e-9 of
  :func:`hisride.hydraulics.elements.laminar_factor`): the "pipes vary" cost,
  about twice the time of the other paths;
* ``body.track_width``: the road coherence becomes per design
  (``scipy.special.kve`` per (frequency, design)), the slower reduction;
* fields no linear ride number depends on (the handling-only ``cg_height``,
  ``yaw_inertia``, ``roll_centre_height``, ``cornering_stiffness``,
  ``load_sensitivity``, ``unsprung_cg_height``, and an orifice valve's
  ``coefficient``, ``discharge_coefficient``, ``area``) are range-checked only.

Speed (benchmarks/bench_sweep.py, one core of this 2-vCPU machine, 4 outputs
x 2 speeds, 0-20 Hz): about 60,000 designs/s for ``typical`` with valves,
accumulators, springs and mass varying (about 40,000/s when every design is
asymmetric), about 35,000/s with the pipes' lengths and diameters varying
too; within 4e-4 of ``rms_quadrature`` on the benchmark's sample (goal 1e-2).
A busy sibling vCPU costs up to a third of that.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from dataclasses import dataclass

import numpy as np
from scipy import special

from ..errors import ParameterError
from ..hydraulics import elements as _el
from ..iso2631 import weighting
from ..params import FIELD_BOUNDS, FIELD_UNITS, Branch, Pipe, Valve, Vehicle, _range_text
from ..ride import RMS_KEYS, _NODES, _W7, _W15, check_road, check_speeds
from ..road import Road, track_psds
from ..vehicle import check_band
from .paths import expand, vehicle_dict

__all__ = ["BatchResult", "evaluate", "DEFAULT_OUTPUTS"]

DEFAULT_OUTPUTS = ("bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left")

#: Fields no linear ride number depends on: the handling-only ones and an orifice
#: valve's quadratic law (its linearisation is the laminar resistance).  A path
#: may name them (they are range-checked); any other field must be one the
#: model reads.
_NO_RIDE_EFFECT = {"cg_height", "yaw_inertia", "roll_centre_height", "cornering_stiffness",
                   "load_sensitivity", "unsprung_cg_height", "coefficient",
                   "discharge_coefficient", "area"}
_MECH_PATHS = tuple(f"{side}.{f}" for side in ("left", "right")
                    for f in ("unsprung_mass", "tyre_stiffness", "tyre_damping",
                              "spring_stiffness", "damper")) + \
    ("body.mass", "body.roll_inertia", "body.half_spacing", "body.track_width")

# Base grid: a linear GK15 panel on [0, _F_LOG] Hz, then panels of _DU in ln f
# (0-20 Hz: 5 panels, 75 nodes); rows that need more are refined.
_F_LOG = 1.0
_DU = 0.9
# Refinement limits (per row).
_MAX_ROUNDS = 40
_MAX_PANELS = 400
# Rows per block of an evaluate call (the refinement keeps per-panel sums of a
# block's unconverged rows; the result does not depend on it).
_BLOCK = 20_000
# (frequency, design) points per chunk of the dense pass: 576 kB a complex
# buffer; the workspace keeps a few dozen of them, reused chunk after chunk.
_CHUNK_NODES = 36_000

#: Timings and counts of the last call (for the benchmarks).
_STATS: dict = {}

_OUT = {  # output -> (signal, ISO 2631 weighting or None)
    "bounce_acc_wk": ("bounce", "Wk"), "roll_acc_we": ("roll", "We"),
    "tyre_force_left": ("tyre_l", None), "tyre_force_right": ("tyre_r", None),
    "deflection_left": ("defl_l", None), "deflection_right": ("defl_r", None),
    "bounce_acc": ("bounce", None), "roll_acc": ("roll", None),
}


@dataclass(frozen=True)
class BatchResult:
    """The ride table of a batch of designs.

    Attributes
    ----------
    columns : dict
        ``{f"{output}@{speed:g}": ndarray (n,)}`` RMS in SI units (m/s^2, rad/s^2,
        N, m), and ``"roll_stiffness"`` [N m/rad], ``"bounce_stiffness"`` [N/m]:
        the static stiffness of :func:`hisride.stiffness` (road held, wheels on
        their tyres, springs plus the HIS's quasi-static K_his(0)); 0 where
        nothing holds the body in that direction (D(0) singular, where
        :func:`hisride.stiffness` raises).  NaN in the rows that carry an error.
    error : ndarray of object (n,)
        None where the design succeeded, else a one-line reason (a parameter
        out of range, rod >= bore, a singular or non-finite response, no
        convergence of the quadrature).
    error_estimate : ndarray (n,)
        The largest estimated relative error of the row's RMS values (nested
        Gauss-Kronrod rule), <= ``rtol`` for every successful row; NaN for an
        invalid design.
    panels : ndarray of int (n,)
        Gauss-Kronrod panels the row's quadrature used (diagnostic): the base
        grid's count, more where the row was refined, 0 for an invalid design.
    """

    columns: dict
    error: np.ndarray
    error_estimate: np.ndarray
    panels: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.error.shape[0])

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of the rows that succeeded."""
        return np.equal(self.error, None)


# ---------------------------------------------------------------------------
# Workspace: the (rows x nodes) temporaries of a chunk live in reused buffers
# ---------------------------------------------------------------------------
#
# A numpy temporary above glibc's mmap threshold (128 kB, fixed when
# MALLOC_TRIM_THRESHOLD_ is set, as Dask workers do) is mapped and
# page-faulted afresh on every operation: 5-8 times the cost of the arithmetic.
# The hot path therefore computes into buffers of a _Work, released to its
# pool at marked points (after each chain step, circuit and chunk).

class _Work:
    """Pools of (nodes, rows) buffers, complex and real, for chunks of up to
    ``cap[1]`` rows; a smaller chunk (``resize``) uses the leading part of each
    buffer (contiguous)."""

    def __init__(self, cap):
        self.cap = tuple(cap)
        self.shape = tuple(cap)
        self.free = {True: [], False: []}          # complex?, list of flat buffers
        self.used = []
        self.views = {}                             # id(flat) -> view of the current shape
        self.scratch_ = {}

    def resize(self, k: int) -> "_Work":
        if k > self.cap[1]:
            raise ValueError("chunk larger than the workspace")
        shape = (self.cap[0], k)
        if shape != self.shape:
            self.shape = shape
            self.views.clear()
        return self

    def new(self, cplx=True):
        pool = self.free[cplx]
        if pool:
            buf = pool.pop()
        else:
            buf = np.empty(self.cap[0] * self.cap[1], _C if cplx else _F)
        self.used.append(buf)
        view = self.views.get(id(buf))
        if view is None:
            view = self.views[id(buf)] = buf[:self.shape[0] * self.shape[1]].reshape(self.shape)
        return view

    def mark(self) -> int:
        return len(self.used)

    def release(self, mark: int, keep=()):
        """Return the buffers taken since ``mark`` to the pool, except ``keep``."""
        ids = set()
        for x in _flat(keep):
            if type(x) is np.ndarray:
                base = x.base
                ids.add(id(base) if base is not None else id(x))
        tail = self.used[mark:]
        del self.used[mark:]
        for buf in tail:
            if id(buf) in ids:
                self.used.append(buf)
            else:
                self.free[buf.dtype is _C].append(buf)

    def scratch(self, key, shape, dtype=float):
        buf = self.scratch_.get(key)
        size = int(np.prod(shape))
        if buf is None or buf.size < size:
            buf = self.scratch_[key] = np.empty(size, dtype)
        return buf[:size].reshape(shape)


_C = np.dtype(complex)
_F = np.dtype(float)


_KEEP = threading.local()


def _workspace(cap) -> _Work:
    """This thread's workspace of capacity ``cap``, kept from call to call (a
    sweep worker calls evaluate once a chunk; fresh buffers would be page-faulted
    in every time).  At most two are kept: the dense pass's and the refinement's."""
    kept = getattr(_KEEP, "works", None)
    if kept is None:
        kept = _KEEP.works = {}
    work = kept.get(tuple(cap))
    if work is None:
        while len(kept) >= 2:
            kept.pop(next(iter(kept)))
        work = kept[tuple(cap)] = _Work(cap)
    work.release(0)
    return work


def _flat(items):
    for x in items:
        if type(x) is tuple or type(x) is list:
            yield from _flat(x)
        else:
            yield x


_CURRENT = threading.local()
_CURRENT.work = None


def _ws():
    return getattr(_CURRENT, "work", None)


def _ufunc(f, x, y):
    """f(x, y) into a workspace buffer when the result is a full (nodes, rows) array."""
    ws = getattr(_CURRENT, "work", None)
    if ws is not None:
        xa, ya = type(x) is np.ndarray, type(y) is np.ndarray
        shape = ws.shape
        if xa and ya:
            sx, sy = x.shape, y.shape
            full = sx == shape or sy == shape or (
                len(sx) == 2 and len(sy) == 2 and max(sx[0], sy[0]) == shape[0]
                and max(sx[1], sy[1]) == shape[1])
            cplx = x.dtype is _C or y.dtype is _C
        elif xa:
            full = x.shape == shape
            cplx = x.dtype is _C or type(y) is complex
        elif ya:
            full = y.shape == shape
            cplx = y.dtype is _C or type(x) is complex
        else:
            full = False
        if full:
            # numpy iterates a cast or an outer broadcast ((nodes, 1) with
            # (1, rows)) through 64-128 kB buffers malloc'd on every call (a fresh
            # mmap when glibc's threshold is fixed): cast the small operand once,
            # and expand the row operand into the output before operating in place
            size = shape[0] * shape[1]
            if cplx:
                if xa and x.dtype is _F and x.size != size:
                    x = x.astype(_C)
                if ya and y.dtype is _F and y.size != size:
                    y = y.astype(_C)
            out = ws.new(cplx)
            if xa and ya and x.size != size and y.size != size:
                if x.shape[0] == 1:
                    np.copyto(out, x)
                    return f(out, y, out=out)
                np.copyto(out, y)
                return f(x, out, out=out)
            return f(x, y, out=out)
    return f(x, y)


def _unary(f, x):
    ws = _ws()
    if ws is not None and type(x) is np.ndarray and x.shape == ws.shape:
        return f(x, out=ws.new(x.dtype is _C))
    return f(x)


# Lazy 2x2 algebra: entries are the Python scalars 0 / 1 (skipped) or arrays.

_NUM = (int, float)


def _is0(x) -> bool:
    return type(x) in _NUM and x == 0


def _is1(x) -> bool:
    return type(x) in _NUM and x == 1


def _mul(x, y):
    if type(x) in _NUM:
        if x == 0:
            return 0
        if x == 1:
            return y
    if type(y) in _NUM:
        if y == 0:
            return 0
        if y == 1:
            return x
    return _ufunc(np.multiply, x, y)


def _add(x, y):
    if type(x) in _NUM and x == 0:
        return y
    if type(y) in _NUM and y == 0:
        return x
    return _ufunc(np.add, x, y)


def _sub(x, y):
    if type(y) in _NUM and y == 0:
        return x
    return _ufunc(np.subtract, x, y)


def _div(x, y):
    if _is1(y):
        return x
    return _ufunc(np.divide, x, y)


def _madd(a, b, c, d):
    """a * b + c * d."""
    return _add(_mul(a, b), _mul(c, d))


def _mat(m1, m2):
    """m1 @ m2 of lazy 2x2 (a, b, c, d) tuples."""
    a1, b1, c1, d1 = m1
    a2, b2, c2, d2 = m2
    return (_madd(a1, a2, b1, c2), _madd(a1, b2, b1, d2), _madd(c1, a2, d1, c2),
            _madd(c1, b2, d1, d2))


_IDENTITY = (1, 0, 0, 1)


# ---------------------------------------------------------------------------
# The friction factor as a table (for pipes whose radius or fluid varies)
# ---------------------------------------------------------------------------

_T_STEP = 1.0 / 64          # lattice step in t = ln(alpha), alpha = r0 sqrt(omega / nu)
_T_SMALL = math.log(0.02)   # below: the small-argument series of I0 / I2
_E45 = np.exp(0.25j * np.pi)
_TABLE: dict = {"k0": 0, "q": None}


def _friction_values(t):
    """sqrt(F) and d sqrt(F) / dt, 1/sqrt(F) and its derivative, at t = ln alpha."""
    x = np.exp(t) * _E45                     # x = r0 sqrt(s / nu), s = j omega
    f = _el.laminar_factor(x)
    ratio = special.ive(1, x) / special.ive(2, x)
    df = x * ratio * (1 - f) + 2 * f         # dF/dt = x dF/dx
    q = np.sqrt(f)
    dq = df / (2 * q)
    return q, dq, 1 / q, -dq / q ** 2


def _table_for(t_max: float):
    """The lattice table (k0, values) covering [_T_SMALL, t_max] (extended as needed)."""
    k_lo = int(math.floor(_T_SMALL / _T_STEP)) - 1
    k_hi = int(math.ceil(t_max / _T_STEP)) + 2
    if _TABLE["q"] is None or _TABLE["k0"] + _TABLE["q"].shape[1] - 1 < k_hi:
        k = np.arange(k_lo, max(k_hi, k_lo + 64) + 1)
        _TABLE["k0"] = k_lo
        _TABLE["q"] = np.array(_friction_values(k * _T_STEP))   # (4, nk)
    return _TABLE["k0"], _TABLE["q"]


def _sqrt_friction(t, table):
    """(sqrt F, 1 / sqrt F) of laminar flow at t = ln(r0 sqrt(omega / nu)): cubic
    Hermite on the lattice table, the small-argument series below ``_T_SMALL``.
    In workspace buffers when ``t`` is a full (nodes, rows) array."""
    k0, tab = table
    ws = _ws()
    if ws is None or t.shape != ws.shape:
        ws = _Work(t.shape)                 # a one-off (small or unusual) shape
    shape = t.shape
    pos = ws.new(False)
    np.maximum(t, _T_SMALL, out=pos)
    pos *= 1.0 / _T_STEP
    pos -= k0
    u = ws.new(False)
    np.floor(pos, out=u)
    idx = ws.scratch("idx", shape, np.intp)
    np.copyto(idx, u, casting="unsafe")
    idx1 = ws.scratch("idx1", shape, np.intp)
    np.add(idx, 1, out=idx1)
    np.subtract(pos, u, out=u)              # u in [0, 1)
    om = ws.new(False)
    np.subtract(1.0, u, out=om)
    om *= om                                # (1 - u)^2
    u2 = ws.new(False)
    np.multiply(u, u, out=u2)
    h00 = ws.new(False)
    np.multiply(u, 2.0, out=h00)
    h00 += 1.0
    h00 *= om                               # (1 + 2u)(1 - u)^2
    h10 = ws.new(False)
    np.multiply(u, om, out=h10)
    h10 *= _T_STEP                          # u (1 - u)^2 H
    h01 = ws.new(False)
    np.multiply(u, -2.0, out=h01)
    h01 += 3.0
    h01 *= u2                               # u^2 (3 - 2u)
    h11 = u
    h11 -= 1.0
    h11 *= u2
    h11 *= _T_STEP                          # u^2 (u - 1) H
    out = []
    tmp = ws.new(True)
    for v, dv in ((tab[0], tab[1]), (tab[2], tab[3])):
        q = ws.new(True)
        np.take(v, idx, out=q, mode="clip")
        q *= h00
        for table_, index, basis in ((dv, idx, h10), (v, idx1, h01), (dv, idx1, h11)):
            np.take(table_, index, out=tmp, mode="clip")
            tmp *= basis
            q += tmp
        out.append(q)
    small = t < _T_SMALL
    if np.any(small):
        y = 0.25j * np.exp(2 * t[small])     # y = x^2 / 4
        f = 2 / y + 4 / 3 - y / 36
        q = np.sqrt(f)
        out[0][small] = q
        out[1][small] = 1 / q
    return out[0], out[1]


# ---------------------------------------------------------------------------
# Structure: the base vehicle's circuits as chains of operations on paths
# ---------------------------------------------------------------------------

_FLUID = "hydraulics.fluid"


class _Op:
    """One chain element: kind in {"shunt", "valve", "pipe", "branch"}.

    ``paths``: the parameters it reads (dotted paths); ``sub``: a branch's
    own chain (list of _Op); ``obj``: the base element (for fixed ops).
    """

    __slots__ = ("kind", "paths", "sub", "obj", "friction", "key")

    def __init__(self, kind, paths, obj=None, sub=(), friction=None):
        self.kind, self.paths, self.obj, self.friction = kind, paths, obj, friction
        self.sub = list(sub)
        self.key = None

    def all_paths(self):
        out = list(self.paths.values())
        for op in self.sub:
            out += op.all_paths()
        return out


def _element_ops(elements, prefix: str, leaves: dict):
    ops = []
    for j, e in enumerate(elements):
        p = f"{prefix}[{j}]"
        if isinstance(e, Valve):
            # an orifice valve is seen linearised: its laminar resistance R_0
            key = "laminar_resistance" if f"{p}.laminar_resistance" in leaves else "resistance"
            ops.append(_Op("valve", {"R": f"{p}.{key}"}, e))
        elif isinstance(e, Pipe):
            ops.append(_Op("pipe", {"L": f"{p}.length", "d": f"{p}.diameter",
                                    "rho": f"{_FLUID}.density", "nu": f"{_FLUID}.viscosity",
                                    "beta": f"{_FLUID}.bulk_modulus"}, e, friction=e.friction))
        elif isinstance(e, Branch):
            a = f"{p}.accumulator"
            acc = {"p": f"{a}.pressure", "n": f"{a}.polytropic_index"}
            if f"{a}.gas_volume" in leaves:
                acc["Vg"] = f"{a}.gas_volume"
            else:       # a precharge: V_m = V_0 (p_0 / p_m)^(1/n)
                acc["V0"], acc["p0"] = f"{a}.precharge_volume", f"{a}.precharge_pressure"
            ops.append(_Op("branch", acc, e, sub=_element_ops(e.elements, f"{p}.elements", leaves)))
        else:
            raise ParameterError(f"{p}", type(e).__name__,
                                 "is not an element the batched evaluator models "
                                 "(valves, pipes and branches)")
    return ops


def _capacitance(op, r):
    """An accumulator's capacitance C = V_m / (n p_m) [m^3/Pa] (per row)."""
    paths = op.paths
    n, pm = r[paths["n"]], r[paths["p"]]
    if "Vg" in paths:
        vm = r[paths["Vg"]]
    else:
        vm = r[paths["V0"]] * (r[paths["p0"]] / pm) ** (1.0 / n)
    return vm / (n * pm)


class _Circuit:
    """A circuit: its ops (chamber shunts included) and port geometry."""

    def __init__(self, i, circuit, hyd, leaves):
        self.index = i
        self.ports = [(p.side, p.chamber) for p in circuit.ports]
        shunts = [_Op("shunt", {"V": f"hydraulics.cylinders.{side}.volume_{ch}",
                                "beta": f"{_FLUID}.bulk_modulus"},
                      hyd.cylinder(side).volume(ch) / hyd.fluid.bulk_modulus)
                  for side, ch in self.ports]
        chain = _element_ops(circuit.elements, f"hydraulics.circuits[{i}].elements", leaves)
        self.ops = [shunts[0]] + chain + [shunts[1]]


def _leaves(node, prefix="", out=None) -> dict:
    """{concrete path: float} of every number of a parsed vehicle file."""
    out = {} if out is None else out
    if isinstance(node, dict):
        for k, v in node.items():
            _leaves(v, f"{prefix}.{k}" if prefix else k, out)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _leaves(v, f"{prefix}[{i}]", out)
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        out[prefix] = float(node)
    return out


def _field(path: str) -> str:
    return path.rsplit(".", 1)[-1]


# ---------------------------------------------------------------------------
# The batch model: parameters per row, fixed terms per grid, responses
# ---------------------------------------------------------------------------

def _same(x, y) -> bool:
    if np.isscalar(x) and np.isscalar(y):
        return x == y
    return bool(np.all(np.asarray(x) == np.asarray(y)))


class _Model:
    """Parameters of the batch (scalars where fixed, (n,) arrays where varied)
    and the structure of the base car."""

    def __init__(self, base: Vehicle, values: dict, n: int):
        self.base, self.n = base, n
        self.values = values                       # path -> float or (n,) array
        self.varied = {p for p, v in values.items() if not np.isscalar(v)}
        hyd = base.hydraulics
        self.circuits = [] if hyd is None else [_Circuit(i, c, hyd, values)
                                                for i, c in enumerate(hyd.circuits)]
        self._plan()

    # -- structure ---------------------------------------------------------
    def read_paths(self) -> set:
        """Every parameter the model reads."""
        out = set(_MECH_PATHS)
        for c in self.circuits:
            for op in c.ops:
                out.update(op.all_paths())
        if self.circuits:
            for side in ("left", "right"):
                out.update(f"hydraulics.cylinders.{side}.{f}" for f in ("bore", "rod"))
        return out

    def fixed(self, op) -> bool:
        return not any(p in self.varied for p in op.all_paths())

    def _signature(self, ops):
        return [(op.kind, op.friction, tuple(self.values[p] for p in op.paths.values()),
                 self._signature(op.sub)) for op in ops]

    def _sig_equal(self, s1, s2) -> bool:
        if len(s1) != len(s2):
            return False
        for (k1, f1, v1, sub1), (k2, f2, v2, sub2) in zip(s1, s2):
            if k1 != k2 or f1 != f2 or len(v1) != len(v2):
                return False
            if not all(_same(a, b) for a, b in zip(v1, v2)):
                return False
            if not self._sig_equal(sub1, sub2):
                return False
        return True

    def _plan(self):
        """Fixed groups, duplicate circuits (computed once), palindromes (z11 = z22)."""
        self.groups = []        # per circuit: list of ("fixed", [ops]) / ("var", op)
        counter = [0]

        def groups(ops):
            out, run = [], []
            for op in ops:
                if self.fixed(op):
                    run.append(op)
                    continue
                if run:
                    out.append(("fixed", run, counter[0]))
                    counter[0] += 1
                    run = []
                if op.kind == "branch":
                    op.key = groups(op.sub)
                out.append(("var", op, None))
            if run:
                out.append(("fixed", run, counter[0]))
                counter[0] += 1
            return out

        sigs = []
        self.unique = []        # (circuit index to compute, [indices sharing it], palindromic)
        for c in self.circuits:
            sig = self._signature(c.ops)
            for u in self.unique:
                if self._sig_equal(sigs[u[0]], sig):
                    u[1].append(c.index)
                    break
            else:
                self.unique.append((c.index, [c.index], self._sig_equal(sig, sig[::-1])))
            sigs.append(sig)
            self.groups.append(groups(c.ops))
        self.n_fixed = counter[0]
        self.fixed_pipes_q = [op for c in self.circuits for op in self._var_pipes(c.ops)
                              if not self._pipe_radius_varies(op)]
        self.table_pipes = [op for c in self.circuits for op in self._var_pipes(c.ops)
                            if self._pipe_radius_varies(op) and op.friction == "dissipative"]

    def _var_pipes(self, ops):
        out = []
        for op in ops:
            if op.kind == "pipe" and not self.fixed(op):
                out.append(op)
            out += self._var_pipes(op.sub)
        return out

    def _pipe_radius_varies(self, op) -> bool:
        return any(op.paths[k] in self.varied for k in ("d", "nu", "rho"))

    # -- rows ----------------------------------------------------------------
    def rows(self, idx) -> dict:
        """The parameters of rows ``idx`` as (1, k) arrays (scalars where fixed): the
        hot path works on (nodes, rows) arrays, rows the long contiguous axis."""
        return {p: (v[idx][None, :] if p in self.varied else v) for p, v in self.values.items()}

    # -- frequency-only terms ------------------------------------------------
    def terms(self, f) -> dict:
        """Everything that depends only on frequency, at the nodes ``f`` (any shape)."""
        s = 2j * np.pi * f
        out = {"s": s, "s2": s * s, "f": f}
        if self.table_pipes:
            out["half_log_omega"] = 0.5 * np.log(2 * np.pi * f)
        hyd = self.base.hydraulics
        cache: dict = {}

        def fixed_tm(op):
            if op.kind == "valve":
                return (1, op.obj.resistance, 0, 1)
            if op.kind == "shunt":
                return (1, 0, s * op.obj, 1)
            if op.kind == "pipe":
                key = ("friction", op.obj.radius, op.obj.friction)
                if key not in cache and op.obj.friction != "lossless":
                    cache[key] = _el.pipe_friction_factor(op.obj, hyd.fluid, s)
                a, b, c, _ = _el.pipe(op.obj, hyd.fluid, s, cache.get(key))
                return (a, b, c, a)
            return (1, 0, _el.branch_admittance(op.obj, hyd.fluid, s, cache), 1)

        def walk(gs):
            for kind, item, key in gs:
                if kind == "fixed":
                    tm = _IDENTITY
                    for op in item:
                        tm = _mat(tm, fixed_tm(op))
                    out[("grp", key)] = tm
                elif item.kind == "branch":
                    walk(item.key)

        for ci, _, _ in self.unique:
            walk(self.groups[ci])
        if hyd is not None:
            for op in self.fixed_pipes_q:
                if op.friction == "lossless":
                    out[("q", id(op))] = (1, 1)
                else:
                    key = ("friction", op.obj.radius, op.obj.friction)
                    if key not in cache:
                        cache[key] = _el.pipe_friction_factor(op.obj, hyd.fluid, s)
                    q = np.sqrt(cache[key])
                    out[("q", id(op))] = (q, 1 / q)
        return out

    # -- per (row, node) -------------------------------------------------------
    def _pipe_tm(self, op, r, t):
        s = t["s"]
        L, d = r[op.paths["L"]], r[op.paths["d"]]
        rho, nu, beta = r[op.paths["rho"]], r[op.paths["nu"]], r[op.paths["beta"]]
        c = np.sqrt(beta / rho)
        area = np.pi * d * d / 4
        if ("q", id(op)) in t:
            q, qi = t[("q", id(op))]
        elif op.friction == "lossless":
            q = qi = 1
        elif op.friction == "linear":
            q = np.sqrt(1 + 32 * nu / (d * d * s))      # F = 1 + 8 nu / (r0^2 s)
            qi = 1 / q
        else:
            tt = _add(np.log(d / 2) - 0.5 * np.log(nu), t["half_log_omega"])
            q, qi = _sqrt_friction(tt, self._table)
        gamma = _mul(_mul(s, L / c), q)
        grow = _unary(np.exp, gamma)
        decay = _div(1.0, grow)
        ch = _mul(_add(grow, decay), 0.5)
        sh = _mul(_sub(grow, decay), 0.5)
        zc = rho * c / area
        return (ch, _mul(sh, _mul(zc, q)), _mul(sh, _mul(1 / zc, qi)), ch)

    def _apply(self, kind, item, key, v, r, t, memo):
        """(element or fixed group) @ v for a lazy column vector v = (v0, v1)."""
        v0, v1 = v
        if kind == "fixed":
            ma, mb, mc, md = t[("grp", key)]
            return _madd(ma, v0, mb, v1), _madd(mc, v0, md, v1)
        op = item
        if op.kind == "valve":                          # [[1, R], [0, 1]]
            return _add(v0, _mul(r[op.paths["R"]], v1)), v1
        if op.kind == "shunt":                          # [[1, 0], [y, 1]]
            y = _mul(t["s"], r[op.paths["V"]] / r[op.paths["beta"]])
            return v0, _add(_mul(y, v0), v1)
        if op.kind == "pipe":
            tm = memo.get(id(op))
            if tm is None:
                tm = memo[id(op)] = self._pipe_tm(op, r, t)
            ma, mb, mc, md = tm
            return _madd(ma, v0, mb, v1), _madd(mc, v0, md, v1)
        y = memo.get(id(op))                            # branch
        if y is None:
            y = memo[id(op)] = self._admittance(op, r, t, memo)
        return v0, _add(_mul(y, v0), v1)

    def _admittance(self, op, r, t, memo):
        """A branch's input admittance Y = (c + d sC) / (a + b sC), (a b; c d) its chain."""
        sc = _mul(t["s"], _capacitance(op, r))
        w0, w1 = self._column(op.key, (1, sc), r, t, memo)
        return _div(w1, w0)

    def _column(self, gs, v, r, t, memo):
        """T @ v for the chain of groups ``gs``, evaluated right to left."""
        ws = _ws()
        mark = ws.mark() if ws is not None else 0
        for kind, item, key in reversed(gs):
            v = self._apply(kind, item, key, v, r, t, memo)
            if ws is not None:
                ws.release(mark, keep=(v, tuple(memo.values())))
        return v

    def port_z(self, ci, pal, r, t):
        """(a, c, d) of unique circuit ``ci``'s chain (chambers included): s Z =
        (s / c) [[a, 1], [1, d]]; d is not computed (0) for a palindromic chain."""
        memo: dict = {}
        a, c = self._column(self.groups[ci], (1, 0), r, t, memo)
        d = 0 if pal else self._column(self.groups[ci], (0, 1), r, t, memo)[1]
        return a, c, d

    def _areas(self, r, side):
        bore, rod = r[f"hydraulics.cylinders.{side}.bore"], r[f"hydraulics.cylinders.{side}.rod"]
        ap = np.pi * bore * bore / 4
        return ap, ap - np.pi * rod * rod / 4

    def port_coefficients(self, r):
        """Per unique circuit: coefficients of (z11, z12, z22) in Ke_ss, Ke_aa, Ke_sa."""
        areas = {side: self._areas(r, side) for side in ("left", "right")} if self.circuits else {}
        out = []
        for ci, members, pal in self.unique:
            coef = {"ss": [0, 0, 0], "aa": [0, 0, 0], "sa": [0, 0, 0]}
            for m in members:
                (s1, c1), (s2, c2) = self.circuits[m].ports
                a1 = areas[s1][0] if c1 == "lower" else -areas[s1][1]
                a2 = areas[s2][0] if c2 == "lower" else -areas[s2][1]
                g1, g2 = (1.0 if s1 == "left" else -1.0), (1.0 if s2 == "left" else -1.0)
                for key, (w1, w2) in (("ss", (1.0, 1.0)), ("aa", (g1, g2))):
                    coef[key][0] = coef[key][0] + a1 * a1 * w1 * w1
                    coef[key][1] = coef[key][1] + 2 * a1 * a2 * w1 * w2
                    coef[key][2] = coef[key][2] + a2 * a2 * w2 * w2
                coef["sa"][0] = coef["sa"][0] + a1 * a1 * g1
                coef["sa"][1] = coef["sa"][1] + a1 * a2 * (g1 + g2)
                coef["sa"][2] = coef["sa"][2] + a2 * a2 * g2
            if pal:   # z22 = z11
                for key in coef:
                    coef[key] = [coef[key][0] + coef[key][2], coef[key][1], 0]
            out.append(coef)
        return out

    def symmetric_rows(self) -> np.ndarray:
        """Rows whose design is mirror symmetric (K_e diagonal, equal corners)."""
        r, n = self.values, self.n
        ok = np.ones(n, dtype=bool)
        for f in ("unsprung_mass", "tyre_stiffness", "tyre_damping", "spring_stiffness", "damper"):
            ok &= np.broadcast_to(r[f"left.{f}"] == r[f"right.{f}"], (n,))
        if self.circuits:
            for coef in self.port_coefficients(r):
                for x in coef["sa"]:
                    ok &= np.broadcast_to(np.asarray(x) == 0, (n,))
        return ok

    def strut(self, r, t):
        """(K_ss, K_aa, K_sa) of the struts: springs, dampers and the HIS, per (row, node)."""
        s = t["s"]
        kl, kr = r["left.spring_stiffness"], r["right.spring_stiffness"]
        cl, cr = r["left.damper"], r["right.damper"]
        mech_s = _add(kl + kr, _mul(s, cl + cr))
        mech_a = _add(kl - kr, _mul(s, cl - cr))
        if not self.circuits:
            return mech_s, mech_s, mech_a
        ws = _ws()
        acc = {"ss": mech_s, "aa": mech_s, "sa": mech_a}
        for (ci, members, pal), coef in zip(self.unique, self.port_coefficients(r)):
            mark = ws.mark() if ws is not None else 0
            a, c, d = self.port_z(ci, pal, r, t)
            inv = _div(s, c)
            # sum_k coef_k z_k = (s / c) (coef_0 a + coef_2 d + coef_1), the first
            # two terms shared between the keys that have the same coefficients
            shared = []
            for key in ("ss", "aa", "sa"):
                w0, w1, w2 = coef[key]
                for (u0, u2), u in shared:
                    if _same(u0, w0) and _same(u2, w2):
                        break
                else:
                    u = _mul(a, w0)
                    if not pal:
                        u = _add(u, _mul(d, w2))
                    shared.append(((w0, w2), u))
                num = _add(u, w1)
                if _is0(num):
                    continue
                acc[key] = _add(acc[key], _mul(inv, num))
            if ws is not None:
                ws.release(mark, keep=tuple(acc.values()))
        return acc["ss"], acc["aa"], acc["sa"]

    # -- the responses -----------------------------------------------------------
    def responses(self, r, t, symmetric: bool, signals):
        """{signal: [(combo, h, c)]}: FRFs per unit in-phase (combo 0: xi_l = xi_r = 1)
        and anti-phase (combo 1: xi_l = -xi_r = 1) road input, |FRF|^2 = c |h|^2."""
        s, s2 = t["s"], t["s2"]
        kss, kaa, ksa = self.strut(r, t)
        ml, mr = r["left.unsprung_mass"], r["right.unsprung_mass"]
        tl = _add(r["left.tyre_stiffness"], _mul(s, r["left.tyre_damping"]))
        ms, inertia = r["body.mass"], r["body.roll_inertia"]
        b = r["body.half_spacing"]
        if not symmetric:
            tr = _add(r["right.tyre_stiffness"], _mul(s, r["right.tyre_damping"]))
            return _general(ml, mr, tl, tr, ms, inertia, b, kss, kaa, ksa, s2, signals)
        out = {}
        mu2 = ml + mr
        t2 = _mul(tl, 2.0)
        wheel = _add(_mul(s2, mu2), t2)            # (m_l + m_r) s^2 + t_l + t_r
        ts = ds = ta = da = None
        need_b = bool(signals & {"bounce", "tyre_l", "tyre_r", "defl_l", "defl_r"})
        need_r = bool(signals & {"roll", "tyre_l", "tyre_r", "defl_l", "defl_r"})
        if need_b:
            a00 = _add(wheel, kss)
            a11 = _add(_mul(s2, ms), kss)
            det_a = _sub(_mul(a00, a11), _mul(kss, kss))
        if need_r:
            bk = _mul(kaa, b)
            c00 = _add(wheel, kaa)
            c11 = _add(_mul(s2, inertia), _mul(bk, b))
            det_c = _sub(_mul(c00, c11), _mul(bk, bk))
        # One division for both blocks; g = t_l s^2 / det.  An FRF may be returned
        # up to a constant factor c (third item: |h|^2 scale, folded into the sums).
        tls2 = _mul(tl, s2)
        if need_b and need_r:
            q = _div(1.0, _mul(det_a, det_c))
            gb, gr = _mul(_mul(det_c, tls2), q), _mul(_mul(det_a, tls2), q)
        elif need_b:
            gb = _mul(_div(1.0, det_a), tls2)
        elif need_r:
            gr = _mul(_div(1.0, det_c), tls2)
        if need_b:
            if "bounce" in signals:                      # s^2 t2 kss / det_a
                out["bounce"] = [(0, _mul(kss, gb), 4.0)]
            if signals & {"tyre_l", "tyre_r"}:   # t_l (1 - w_s) without cancellation
                ts = _mul(_madd(a11, mu2, kss, ms), gb)
            if signals & {"defl_l", "defl_r"}:           # -s^2 t2 m_s / det_a
                ds = _mul(gb, ms)
        if need_r:
            if "roll" in signals:
                out["roll"] = [(1, _mul(bk, gr), 4.0)]
            if signals & {"tyre_l", "tyre_r"}:
                ta = _mul(_madd(c11, mu2, kaa, inertia), gr)
            if signals & {"defl_l", "defl_r"}:
                da = _mul(gr, inertia)
        # the right side is the mirror image: the same in-phase and the opposite
        # anti-phase response (the sign is lost in |h|^2)
        for sig, hs, ha, c in (("tyre_l", ts, ta, 1.0), ("tyre_r", ts, ta, 1.0),
                               ("defl_l", ds, da, 4.0), ("defl_r", ds, da, 4.0)):
            if sig in signals:
                out[sig] = [(0, hs, c), (1, ha, c)]
        return out

    # -- static stiffness ----------------------------------------------------------
    def static_stiffness(self, r):
        """(bounce [N/m], roll [N m/rad]) = 1 / [D(0)^-1]_qq, rows of ``r``."""
        kl, kr = r["left.spring_stiffness"], r["right.spring_stiffness"]
        kss, ksa = kl + kr, kl - kr
        kaa = kss
        if self.circuits:
            beta = r[f"{_FLUID}.bulk_modulus"]

            def capacitance(ops):
                total = 0.0
                for op in ops:
                    if op.kind == "pipe":
                        d = r[op.paths["d"]]
                        total = total + np.pi * d * d / 4 * r[op.paths["L"]] / beta
                    elif op.kind == "branch":
                        total = total + _capacitance(op, r) + capacitance(op.sub)
                    elif op.kind == "shunt":
                        total = total + r[op.paths["V"]] / beta
                return total

            for (ci, members, pal), coef in zip(self.unique, self.port_coefficients(r)):
                z = 1.0 / capacitance(self.circuits[ci].ops)
                kss = kss + z * (coef["ss"][0] + coef["ss"][1] + coef["ss"][2])
                kaa = kaa + z * (coef["aa"][0] + coef["aa"][1] + coef["aa"][2])
                ksa = ksa + z * (coef["sa"][0] + coef["sa"][1] + coef["sa"][2])
        tl, tr = r["left.tyre_stiffness"], r["right.tyre_stiffness"]
        b = r["body.half_spacing"]
        # D(0) in q: A (bounce), C (roll), B (coupling; zero for a symmetric design)
        a00, a01, a11 = tl + tr + kss, -kss, kss
        c00, c01, c11 = tl + tr + kaa, -b * kaa, b * b * kaa
        b00, b01, b10, b11 = tl - tr + ksa, -b * ksa, -ksa, b * ksa
        det_a = a00 * a11 - a01 * a01
        det_c = c00 * c11 - c01 * c01
        # decoupled: bounce = det A / a00, roll = det C / c00 (0 where a block is singular)
        bounce_sym, roll_sym = det_a / a00, det_c / c00
        i00, i01, i11 = a11 / det_a, -a01 / det_a, a00 / det_a
        p00, p01 = i00 * b00 + i01 * b10, i00 * b01 + i01 * b11     # A^-1 B
        p10, p11 = i01 * b00 + i11 * b10, i01 * b01 + i11 * b11
        s00 = c00 - (b00 * p00 + b10 * p10)
        s01 = c01 - (b00 * p01 + b10 * p11)
        s11 = c11 - (b01 * p01 + b11 * p11)
        det_s = s00 * s11 - s01 * s01
        j00, j01, j11 = s11 / det_s, -s01 / det_s, s00 / det_s     # S^-1
        # [D^-1]_yy = [A^-1 + P S^-1 P^T]_11 ; [D^-1]_thth = [S^-1]_11
        inv_yy = i11 + (p10 * (j00 * p10 + j01 * p11) + p11 * (j01 * p10 + j11 * p11))
        bounce, roll = 1.0 / inv_yy, 1.0 / j11
        coupled = np.asarray((b00 != 0) | (b11 != 0))
        bounce = np.where(coupled, bounce, bounce_sym)
        roll = np.where(coupled, roll, roll_sym)
        # a singular D(0) (no spring holds the body in that direction): stiffness 0
        return (np.where(np.isfinite(bounce), bounce, 0.0),
                np.where(np.isfinite(roll), roll, 0.0))


def _same_value(x, y) -> bool:
    """x == y for scalars or small arrays (frequency-only terms), else False."""
    if x is y:
        return True
    if type(x) in _NUM and type(y) in _NUM:
        return x == y
    if type(x) is np.ndarray and type(y) is np.ndarray and x.shape == y.shape and x.size <= 4096:
        return bool(np.array_equal(x, y))
    return False


def _general(ml, mr, tl, tr, ms, inertia, b, kss, kaa, ksa, s2, signals):
    """Responses of any design: D_q q = P^T F xi by 2x2 block elimination,

    D_q = [[A, B], [B^T, C]] with A the bounce block (w_s, y), C the roll block
    (w_a, theta) and B = [[m_d s^2 + t_d + k_sa, -b k_sa], [-k_sa, b k_sa]] their
    coupling (m_d, t_d the left-right differences of the wheel masses and tyres;
    zero for a mirror-symmetric design).  With v = D_q^-1 e0 and u = D_q^-1 e2
    (D_q symmetric, so u0 = v2), the in-phase input is the rhs (t2, 0, td, 0)
    and the anti-phase one (td, 0, t2, 0).
    """
    t2 = _add(tl, tr)
    td = 0 if _same_value(tl, tr) else _sub(tl, tr)
    m2 = ml + mr
    md = 0 if _same_value(ml, mr) else ml - mr
    wheel = _add(_mul(s2, m2), t2)
    a00 = _add(wheel, kss)
    a11 = _add(_mul(s2, ms), kss)
    bk = _mul(kaa, b)
    c00 = _add(wheel, kaa)
    c11 = _add(_mul(s2, inertia), _mul(bk, b))
    b00 = _add(_add(_mul(s2, md), td), ksa)
    b11 = None if b00 is ksa else _mul(ksa, b)  # b01 = -b11, b10 = -ksa
    ia = _div(1.0, _sub(_mul(a00, a11), _mul(kss, kss)))
    i00, i01, i11 = _mul(a11, ia), _mul(kss, ia), _mul(a00, ia)     # A^-1 (a01 = -kss)
    if b00 is ksa:
        # equal wheels and tyres: B = k_sa [[1, -b], [-1, b]] has rank one, and
        # P = A^-1 B = [[p00, -b p00], [p10, -b p10]]
        p00 = _mul(_sub(i00, i01), ksa)
        p10 = _mul(_sub(i01, i11), ksa)
        kd = _mul(ksa, _sub(p10, p00))
        s00 = _add(c00, kd)                                          # S = C - B^T P
        bkd = _mul(kd, b)
        ns01 = _add(bk, bkd)                                         # -s01
        s11 = _add(c11, _mul(bkd, b))
        i_s = _div(1.0, _sub(_mul(s00, s11), _mul(ns01, ns01)))
        u2, u3 = _mul(s11, i_s), _mul(ns01, i_s)                   # S^-1 e0
        w = _sub(u2, _mul(u3, b))
        nu0, nu1 = _mul(p00, w), _mul(p10, w)                        # u_top = -P S^-1 e0
        nv3 = _mul(p00, _sub(u3, _mul(_mul(s00, i_s), b)))          # v_bot = -S^-1 P^T e0
        y = _sub(nu0, _mul(nv3, b))
        v0, v1 = _add(i00, _mul(p00, y)), _add(i01, _mul(p10, y))    # A^-1 e0 - P v_bot
    else:
        # P = A^-1 B
        p00 = _sub(_mul(i00, b00), _mul(i01, ksa))
        p10 = _sub(_mul(i01, b00), _mul(i11, ksa))
        p01 = _mul(_sub(i01, i00), b11)
        p11 = _mul(_sub(i11, i01), b11)
        # Schur complement S = C - B^T P; ns01 = -s01
        s00 = _add(_sub(c00, _mul(b00, p00)), _mul(ksa, p10))
        ns01 = _sub(_add(bk, _mul(b00, p01)), _mul(ksa, p11))
        s11 = _sub(c11, _mul(b11, _sub(p11, p01)))
        i_s = _div(1.0, _sub(_mul(s00, s11), _mul(ns01, ns01)))
        u2, u3 = _mul(s11, i_s), _mul(ns01, i_s)                   # S^-1 e0
        nu0 = _madd(p00, u2, p01, u3)                                # u_top = -P S^-1 e0
        nu1 = _madd(p10, u2, p11, u3)
        nv3 = _madd(u3, p00, _mul(s00, i_s), p01)                    # v_bot = -S^-1 P^T e0
        v0 = _add(i00, _madd(p00, nu0, p01, nv3))                    # A^-1 e0 - P v_bot
        v1 = _add(i01, _madd(p10, nu0, p11, nv3))
    u0, u1 = _mul(nu0, -1.0), _mul(nu1, -1.0)
    v2 = u0                                                          # D^-1 symmetric
    v3 = _mul(nv3, -1.0)
    if _is0(td):        # equal tyres: q_s = t2 v, q_a = t2 u
        combos = ((0, (v0, v1, v2, v3), t2), (1, (u0, u1, u2, u3), t2))
    else:
        combos = ((0, tuple(_madd(t2, x, td, y) for x, y in zip((v0, v1, v2, v3),
                                                                 (u0, u1, u2, u3))), 1),
                  (1, tuple(_madd(td, x, t2, y) for x, y in zip((v0, v1, v2, v3),
                                                                 (u0, u1, u2, u3))), 1))
    out = {}
    s2g = {}
    for combo, (q0, q1, q2, q3), g in combos:
        xr = 1.0 if combo == 0 else -1.0
        if id(g) not in s2g:
            s2g[id(g)] = (_mul(s2, g), _mul(tl, g), _mul(tr, g))
        s2t, tlg, trg = s2g[id(g)]
        h = {}
        if "bounce" in signals:
            h["bounce"] = _mul(q1, s2t)
        if "roll" in signals:
            h["roll"] = _mul(q3, s2t)
        if "tyre_l" in signals:                                      # t_l (1 - y_wl)
            h["tyre_l"] = _sub(tl, _mul(_add(q0, q2), tlg))
        if "tyre_r" in signals:                                      # t_r (xi_r - y_wr)
            h["tyre_r"] = _sub(_mul(tr, xr), _mul(_sub(q0, q2), trg))
        if signals & {"defl_l", "defl_r"}:
            es, ea = _sub(q1, q0), _sub(_mul(q3, b), q2)
            if "defl_l" in signals:
                h["defl_l"] = _mul(_add(es, ea), g)
            if "defl_r" in signals:
                h["defl_r"] = _mul(_sub(es, ea), g)
        for name, val in h.items():
            out.setdefault(name, []).append((combo, val, 1.0))
    return out


# ---------------------------------------------------------------------------
# Grid, weights and reduction
# ---------------------------------------------------------------------------

class _Panels:
    """All panels of a batch: the base grid and the bisections rows asked for."""

    def __init__(self, band):
        lo, hi = band
        self.lo, self.hi, self.log = [], [], []
        self.children = {}
        if lo <= 0:
            f1 = min(_F_LOG, hi)
            self._new(0.0, f1, False)
            start = f1
        else:
            start = lo
        if hi > start:
            n = max(1, int(math.ceil(math.log(hi / start) / _DU - 1e-9)))
            edges = np.linspace(math.log(start), math.log(hi), n + 1)
            for a, b in zip(edges[:-1], edges[1:]):
                self._new(float(a), float(b), True)
        self.n_base = len(self.lo)

    def _new(self, a, b, log):
        self.lo.append(a)
        self.hi.append(b)
        self.log.append(log)
        return len(self.lo) - 1

    def split(self, ids) -> np.ndarray:
        """The two children of each panel in ``ids``, (len, 2)."""
        uniq, inv = np.unique(ids, return_inverse=True)
        out = np.empty((uniq.size, 2), dtype=np.intp)
        for k, i in enumerate(uniq.tolist()):
            ch = self.children.get(i)
            if ch is None:
                mid = 0.5 * (self.lo[i] + self.hi[i])
                ch = (self._new(self.lo[i], mid, self.log[i]),
                      self._new(mid, self.hi[i], self.log[i]))
                self.children[i] = ch
            out[k] = ch
        return out[inv]

    def nodes(self, ids):
        """Nodes f (len, 15) [Hz] and the K15 and K15 - G7 weights (len, 15) [df]."""
        lo, hi = np.asarray(self.lo)[ids], np.asarray(self.hi)[ids]
        log = np.asarray(self.log)[ids]
        mid, half = (lo + hi) / 2, (hi - lo) / 2
        x = mid[:, None] + half[:, None] * _NODES[None, :]
        f = np.where(log[:, None], np.exp(x), x)
        jac = half[:, None] * np.where(log[:, None], f, 1.0)
        return f, jac * _W15, jac * (_W15 - _W7)


class _Weights:
    """Quadrature x road x weighting weights per (signal, combo), for a set of panels."""

    def __init__(self, outputs, speeds, road, signals_of):
        self.outputs, self.speeds, self.road = outputs, speeds, road
        self.signals_of = signals_of        # {signal: [output indices]}

    def factors(self, f, b) -> dict:
        """Per-node factors: ("G", combo, speed index) the road PSD of the in-phase
        (0) / anti-phase (1) input, ("W", name) |W|^2 of the weightings used."""
        out = {}
        for vi, v in enumerate(self.speeds):
            gs, ga = track_psds(self.road, f / v, b)
            out[("G", 0, vi)], out[("G", 1, vi)] = gs / v, ga / v
        for o in self.outputs:
            name = _OUT[o][1]
            if name is not None and ("W", name) not in out:
                out[("W", name)] = _weighting_sq(name, f)
        return out

    def tables(self, f, wk, wd, b):
        """{(signal, combo): (P, ncol, 15)} for nodes f (P, 15); columns (output, speed, K/D)."""
        fac = self.factors(f, b)
        out = {}
        for sig, idx in self.signals_of.items():
            for combo in (0, 1):
                cols = []
                for o in idx:
                    name = _OUT[self.outputs[o]][1]
                    w = 1.0 if name is None else fac[("W", name)]
                    for vi in range(len(self.speeds)):
                        g = fac[("G", combo, vi)] * w
                        cols += [g * wk, g * wd]
                out[(sig, combo)] = np.ascontiguousarray(np.stack(cols, axis=1))
        return out


@functools.lru_cache(maxsize=None)
def _weighting_poly(name: str):
    """Numerator and denominator coefficients of the ISO 2631-1 weighting ``name``."""
    w = weighting(name)
    return tuple(np.asarray(c[0][0], dtype=float) for c in (w.num, w.den))


def _weighting_sq(name, f) -> np.ndarray:
    """|W(j 2 pi f)|^2 (as :func:`hisride.iso2631.weighting_abs`, any shape)."""
    num, den = _weighting_poly(name)
    s = 2j * np.pi * np.asarray(f, dtype=float)
    return np.abs(np.polyval(num, s) / np.polyval(den, s)) ** 2


def _squares(h, shape, out):
    """|h|^2 as interleaved (re^2, im^2) into ``out`` (nodes, 2 rows)."""
    if not (isinstance(h, np.ndarray) and h.shape == shape and h.flags.c_contiguous):
        h = np.ascontiguousarray(np.broadcast_to(h, shape), dtype=complex)
    return np.square(h.view(np.float64), out=out)


def _pairs(x):
    """Sum of the re^2 and im^2 columns of a (..., 2 k) array: (..., k)."""
    return x[..., 0::2] + x[..., 1::2]


def _panel_terms(terms, u):
    """Column ``u`` (as a (15, 1) view) of every (15, n) array of ``terms``."""
    def col(x):
        if type(x) is tuple:
            return tuple(col(y) for y in x)
        if type(x) is np.ndarray and x.ndim == 2:
            return x[:, u:u + 1]
        return x
    return {key: col(x) for key, x in terms.items()}


def _reduce_dense(resp, wt, signals_of, k, n_panels, n_o, n_v, ws):
    """Per (panel, row): K15 and K15 - G7 sums, (P, n_o, n_v, 2, k) (a workspace
    scratch array: use it before the next chunk); shared weights
    ``wt[(signal, combo)]`` (P, ncol, 15)."""
    nodes = n_panels * 15
    acc = ws.scratch("acc", (n_panels, n_o, n_v, 2, k))
    acc.fill(0.0)
    sq = ws.scratch("sq", (nodes, 2 * k))
    for sig, pairs in resp.items():
        idx = signals_of[sig]
        for combo, h, c in pairs:
            x = _squares(h, (nodes, k), sq).reshape(n_panels, 15, 2 * k)
            w = wt[(sig, combo)]
            res = np.matmul(w, x, out=ws.scratch(("mm", w.shape[1]), (n_panels, w.shape[1], 2 * k)))
            pr = ws.scratch(("pairs", w.shape[1]), (n_panels, w.shape[1], k))
            res = np.add(res[..., 0::2], res[..., 1::2], out=pr)
            res = res.reshape(n_panels, len(idx), n_v, 2, k)
            if c != 1.0:
                res *= c
            if len(idx) == 1:
                acc[:, idx[0]] += res[:, 0]
            else:
                acc[:, idx] += res
    return acc


def _reduce_factors(resp, fac, wkd, outputs, signals_of, k, n_panels, n_o, n_v):
    """As :func:`_reduce_dense`, (P, n_o, n_v, 2, k), from per-node factors: ``fac``
    as :meth:`_Weights.factors` broadcastable to (P, 15, k),
    ``wkd`` the (K15, K15 - G7) weights broadcastable to (P, 15, k, 2)."""
    acc = np.zeros((n_panels, n_o, n_v, 2, k))
    w = np.broadcast_to(wkd, (n_panels, 15, k, 2))
    for sig, pairs in resp.items():
        for combo, h, c in pairs:
            h = np.broadcast_to(h, (n_panels * 15, k)).reshape(n_panels, 15, k)
            x = c * (h.real * h.real + h.imag * h.imag)
            for o in signals_of[sig]:
                name = _OUT[outputs[o]][1]
                xo = x if name is None else x * fac[("W", name)]
                for vi in range(n_v):
                    g = np.broadcast_to(xo * fac[("G", combo, vi)], (n_panels, 15, k))
                    acc[:, o, vi] += np.einsum("pjk,pjkw->pwk", g, w)
    return acc


# ---------------------------------------------------------------------------
# evaluate
# ---------------------------------------------------------------------------

def _validate(paths, values, data, leaves):
    """Concrete paths per parameter column, the values array, checks of the call."""
    if isinstance(paths, str) or not hasattr(paths, "__iter__"):
        raise ParameterError("paths", paths, "must be a sequence of dotted paths")
    paths = list(paths)
    try:
        vals = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("values", values,
                             "must be an (n, len(paths)) array of numbers") from None
    if vals.ndim == 1 and len(paths) == 1:
        vals = vals[:, None]
    if vals.ndim != 2 or vals.shape[1] != len(paths):
        raise ParameterError("values", f"<array of shape {vals.shape}>",
                             f"must have shape (n, {len(paths)}): one column per path")
    concrete = []
    for p in paths:
        cps = expand(data, p)
        for cp in cps:
            if cp not in leaves or _field(cp) not in FIELD_BOUNDS:
                raise ParameterError("parameters.path", p,
                                     f"names {cp}, which is not a parameter of the ride model")
        concrete.append(cps)
    return paths, vals, concrete


def _check_modelled(model, paths, concrete) -> None:
    """A ParameterError for a path the model neither reads nor knows to be
    irrelevant to the ride (a field this evaluator does not know)."""
    read = model.read_paths()
    for p, cps in zip(paths, concrete):
        for cp in cps:
            if cp not in read and _field(cp) not in _NO_RIDE_EFFECT:
                raise ParameterError("parameters.path", p,
                                     f"names {cp}, which the batched evaluator does not model")


def _row_errors(model: _Model, vals, concrete, n) -> np.ndarray:
    """One-line reason per invalid row (None where valid), as hisride's own checks word it."""
    err = np.full(n, None, dtype=object)
    bad = np.zeros(n, dtype=bool)
    done = set()
    for col, cps in enumerate(concrete):
        for cp in cps:
            if cp in done:
                continue
            done.add(cp)
            x = model.values[cp]
            fld = _field(cp)
            lo, hi = FIELD_BOUNDS[fld]
            with np.errstate(invalid="ignore"):
                out = ~((x >= lo) & (x <= hi))
            for i in np.flatnonzero(out & ~bad):
                err[i] = str(ParameterError(cp, float(x[i]), _range_text(fld, FIELD_UNITS[fld])))
            bad |= out
    for side in ("left", "right"):
        key = f"hydraulics.cylinders.{side}"
        if model.base.hydraulics is None or not ({f"{key}.bore", f"{key}.rod"} & model.varied):
            continue
        bore = np.broadcast_to(model.values[f"{key}.bore"], (n,))
        rod = np.broadcast_to(model.values[f"{key}.rod"], (n,))
        out = (rod >= bore) & ~bad
        for i in np.flatnonzero(out):
            err[i] = str(ParameterError(f"{key}.rod", float(rod[i]),
                                        f"must be smaller than the bore ({float(bore[i])} m)"))
        bad |= out
    for c in model.circuits:                 # a precharge is at most the static pressure
        for op in _all_ops(c.ops):
            if op.kind != "branch" or "p0" not in op.paths:
                continue
            if not ({op.paths["p0"], op.paths["p"]} & model.varied):
                continue
            p0 = np.broadcast_to(model.values[op.paths["p0"]], (n,))
            pm = np.broadcast_to(model.values[op.paths["p"]], (n,))
            out = (p0 > pm) & ~bad
            for i in np.flatnonzero(out):
                err[i] = str(ParameterError(op.paths["p0"], float(p0[i]),
                                            f"must be at most the static pressure "
                                            f"({float(pm[i]):g} Pa)"))
            bad |= out
    return err


def _all_ops(ops):
    for op in ops:
        yield op
        yield from _all_ops(op.sub)


def evaluate(base, paths, values, speeds=(10.0, 30.0), outputs=DEFAULT_OUTPUTS,
             band_hz=(0.0, 20.0), road=None, rtol=1e-3, chunk=None) -> BatchResult:
    """The ride table (RMS of ``outputs`` at each speed, static stiffness) of many designs.

    Parameters
    ----------
    base : Vehicle
        The half-car every design starts from (symmetric or not).
    paths : sequence of str
        Dotted paths into the vehicle file (:mod:`hisride.sweep.paths`); ``[*]``
        sets every item.  Every numeric field of a half-car file is accepted
        (see the module docstring for how each is batched).
    values : array_like, shape (n, len(paths))
        One row per design; each column's value is set on all expansions of
        its path (a later path overrides an earlier one on a shared field).
    speeds : sequence of float
        [m/s].
    outputs : sequence of str
        Members of :data:`hisride.RMS_KEYS`.
    band_hz : (float, float)
        Finite integration band [Hz].
    road : Road, optional
        Default: the paper's average road, ``hisride.Road()``.
    rtol : float
        Target relative error of every RMS value (estimated by the nested
        rule; rows above it are refined), in [1e-6, 0.05].
    chunk : int, optional
        Designs per chunk of the dense pass (default: about ``_CHUNK_NODES``
        (frequency, design) points a chunk).  The result does not depend on it.

    Returns
    -------
    BatchResult
        Invalid designs (a value outside :data:`hisride.params.FIELD_BOUNDS`,
        rod >= bore) and designs the model cannot evaluate (a singular or
        non-finite response, no convergence) are rows with their ``error``.

    Raises
    ------
    ParameterError
        For a malformed call (unknown path or output, bad shapes, band,
        speeds, road or rtol) -- never for a bad design.

    Examples
    --------
    >>> import numpy as np, hisride
    >>> from hisride.sweep.batch import evaluate
    >>> res = evaluate(hisride.typical(),
    ...                ["hydraulics.circuits[*].elements[2].accumulator.gas_volume"],
    ...                np.array([[4e-4], [8e-4], [1.6e-3]]))
    >>> sorted(res.columns)[:2]
    ['bounce_acc_wk@10', 'bounce_acc_wk@30']
    >>> bool(np.all(res.error_estimate <= 1e-3))
    True
    """
    if not isinstance(base, Vehicle):
        raise ParameterError("base", base, "must be a half-car hisride Vehicle (hisride.typical(), "
                                           "hisride.load_vehicle(path))")
    speeds = check_speeds(speeds)
    if isinstance(outputs, str) or not hasattr(outputs, "__iter__"):
        raise ParameterError("outputs", outputs, f"must be a sequence of {', '.join(RMS_KEYS)}")
    outputs = tuple(outputs)
    for o in outputs:
        if o not in RMS_KEYS:
            raise ParameterError("outputs", o, f"must be one of {', '.join(RMS_KEYS)}")
    if not outputs or len(set(outputs)) != len(outputs):
        raise ParameterError("outputs", outputs, "must be a non-empty sequence of distinct outputs")
    band = check_band(band_hz, finite="for the batched quadrature")
    road = Road() if road is None else check_road(road)
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not 1e-6 <= rtol <= 0.05:
        raise ParameterError("rtol", rtol, "must be a number in [1e-6, 0.05]")
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer))
                              or chunk < 1):
        raise ParameterError("chunk", chunk, "must be a positive integer (designs per chunk)")

    data = vehicle_dict(base)
    leaves = _leaves(data)
    paths, vals, concrete = _validate(paths, values, data, leaves)
    n = vals.shape[0]
    params = dict(leaves)
    for col, cps in enumerate(concrete):
        for cp in cps:
            params[cp] = vals[:, col].copy()
    model = _Model(base, params, n)
    _check_modelled(model, paths, concrete)
    errors = _row_errors(model, vals, concrete, n)
    valid = np.equal(errors, None)

    n_o, n_v = len(outputs), len(speeds)
    columns = {f"{o}@{v:g}": np.full(n, np.nan) for o in outputs for v in speeds}
    estimate = np.full(n, np.nan)
    npanels = np.zeros(n, dtype=int)
    roll_k, bounce_k = np.full(n, np.nan), np.full(n, np.nan)
    rows = np.flatnonzero(valid)
    if rows.size:
        for b0 in range(0, rows.size, 4096):        # small temporaries (no mmap)
            part = rows[b0:b0 + 4096]
            with np.errstate(all="ignore"):
                kb, kr = model.static_stiffness(model.rows(part))
            bounce_k[part] = np.broadcast_to(np.asarray(kb, dtype=float).reshape(-1), part.shape)
            roll_k[part] = np.broadcast_to(np.asarray(kr, dtype=float).reshape(-1), part.shape)
        ms = np.empty((rows.size, n_o, n_v))
        est = np.empty(rows.size)
        why = np.full(rows.size, None, dtype=object)
        for b0 in range(0, rows.size, _BLOCK):      # bounds the refinement's memory
            blk = slice(b0, b0 + _BLOCK)
            ms[blk], est[blk], npanels[rows[blk]], why[blk] = _integrate(
                model, rows[blk], outputs, speeds, band, road, rtol, chunk)
        for oi, o in enumerate(outputs):
            for vi, v in enumerate(speeds):
                columns[f"{o}@{v:g}"][rows] = np.sqrt(np.maximum(ms[:, oi, vi], 0.0))
        estimate[rows] = est
        bad = np.flatnonzero(np.not_equal(why, None))
        errors[rows[bad]] = why[bad]
        failed = np.not_equal(errors, None)
        for col in columns.values():
            col[failed] = np.nan
        bounce_k[~valid] = roll_k[~valid] = np.nan
    columns["roll_stiffness"] = roll_k
    columns["bounce_stiffness"] = bounce_k
    return BatchResult(columns, errors, estimate, npanels)


def _integrate(model, rows, outputs, speeds, band, road, rtol, chunk):
    """Mean squares (k, n_o, n_v), error estimates (k,) and failure reasons of ``rows``."""
    n_o, n_v = len(outputs), len(speeds)
    k_all = rows.size
    _STATS.clear()
    signals_of: dict = {}
    for oi, o in enumerate(outputs):
        signals_of.setdefault(_OUT[o][0], []).append(oi)
    signals = set(signals_of)
    track_varies = "body.track_width" in model.varied
    b_const = model.values["body.track_width"]
    weights = _Weights(outputs, speeds, road, signals_of)
    panels = _Panels(band)
    sym = model.symmetric_rows()[rows]
    if model.table_pipes:
        model._table = _table_for(_t_max(model, rows, band))
    tol = 2.0 * rtol                       # on the mean square

    ms = np.zeros((k_all, n_o, n_v))
    err = np.zeros((k_all, n_o, n_v))
    npan = np.full(k_all, panels.n_base)
    why = [None] * k_all

    base_ids = np.arange(panels.n_base)
    f, wk, wd = panels.nodes(base_ids)
    nodes = f.size
    dense_terms = model.terms(f.reshape(-1, 1))
    dense_w = None if track_varies else weights.tables(f, wk, wd, b_const)
    if chunk is None:
        chunk = max(8, _CHUNK_NODES // nodes)
    _STATS["chunk"] = chunk

    t_start = time.process_time()
    # item storage for rows that need refinement
    item_row, item_panel, item_k, item_d = [], [], [], []
    work = _workspace((nodes, chunk))
    for start in range(0, k_all, chunk):
        loc = np.arange(start, min(start + chunk, k_all))
        for symmetric in (True, False):
            sel = loc[sym[loc] == symmetric]
            if sel.size == 0:
                continue
            r = model.rows(rows[sel])
            ws = work.resize(sel.size)
            _CURRENT.work = ws
            try:
                with np.errstate(all="ignore"):
                    resp = model.responses(r, dense_terms, symmetric, signals)
                    if dense_w is not None:
                        acc = _reduce_dense(resp, dense_w, signals_of, sel.size, panels.n_base,
                                            n_o, n_v, ws)
                    else:
                        fac = weights.factors(f[:, :, None], r["body.track_width"][:, None, :])
                        acc = _reduce_factors(resp, fac, np.stack([wk, wd], -1)[:, :, None],
                                              outputs, signals_of, sel.size, panels.n_base,
                                              n_o, n_v)
                    del resp
                    # sums over panels in acc's own layout (no copy of strided views)
                    ms[sel] = acc[:, :, :, 0].sum(axis=0).transpose(2, 0, 1)
                    absd = ws.scratch("absd", acc[:, :, :, 1].shape)
                    np.abs(acc[:, :, :, 1], out=absd)
                    err[sel] = absd.sum(axis=0).transpose(2, 0, 1)
                    todo = ~_converged(ms[sel], err[sel], tol)
                    if np.any(todo):
                        rr = sel[todo]
                        item_row.append(np.repeat(rr, panels.n_base))
                        item_panel.append(np.tile(base_ids, rr.size))
                        item_k.append(acc[:, :, :, 0, todo].transpose(3, 0, 1, 2)
                                      .reshape(-1, n_o, n_v))
                        item_d.append(acc[:, :, :, 1, todo].transpose(3, 0, 1, 2)
                                      .reshape(-1, n_o, n_v))
            finally:
                _CURRENT.work = None
                ws.release(0)
    _STATS["dense_s"] = time.process_time() - t_start
    _STATS["refined_rows"] = int(sum(np.unique(x).size for x in item_row))
    _STATS["nodes"] = nodes
    t_start = time.process_time()
    if item_row:
        _refine(model, rows, sym, panels, weights, signals, signals_of, track_varies,
                _workspace((15, max(16, _CHUNK_NODES // 15))),
                np.concatenate(item_row), np.concatenate(item_panel),
                np.concatenate(item_k), np.concatenate(item_d), ms, err, npan, why, tol, n_o, n_v)
    _STATS["refine_s"] = time.process_time() - t_start
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = 0.5 * np.max(err / np.maximum(np.abs(ms), np.finfo(float).tiny), axis=(1, 2))
    bad = ~(np.all(np.isfinite(ms), axis=(1, 2)) & np.isfinite(rel))
    for k in np.flatnonzero(bad):
        if why[k] is None:
            why[k] = ("singular: the response is not finite in the band (an undamped resonance, "
                      "or an input the model cannot evaluate)")
    rel = np.where(np.isfinite(rel), rel, np.nan)
    return ms, rel, npan, why


def _t_max(model, rows, band) -> float:
    """Largest ln(r0 sqrt(omega / nu)) a table pipe reaches in the band (rows ``rows``)."""
    out = -np.inf
    for op in model.table_pipes:
        d = np.max(np.broadcast_to(model.values[op.paths["d"]], (model.n,))[rows])
        nu = np.min(np.broadcast_to(model.values[op.paths["nu"]], (model.n,))[rows])
        out = max(out, math.log(d / 2) + 0.5 * math.log(2 * math.pi * band[1]) - 0.5 * math.log(nu))
    return float(out)


def _converged(ms, err, tol) -> np.ndarray:
    scale = np.maximum(np.abs(ms), np.finfo(float).tiny)
    with np.errstate(invalid="ignore"):
        ok = np.all(err <= tol * scale, axis=(1, 2))
    return ok | ~np.all(np.isfinite(ms), axis=(1, 2)) | ~np.all(np.isfinite(err), axis=(1, 2))


def _refine(model, rows, sym, panels, weights, signals, signals_of, track_varies, work,
            it_row, it_panel, it_k, it_d, ms, err, npan, why, tol, n_o, n_v):
    """Bisect each unconverged row's worst panels until it meets ``tol`` (row by row,
    batched over every (row, panel) pair of the batch)."""
    b_const = model.values["body.track_width"]
    tiny = np.finfo(float).tiny
    order = np.argsort(it_row, kind="stable")              # items stay sorted by row
    it_row, it_panel, it_k, it_d = it_row[order], it_panel[order], it_k[order], it_d[order]
    for rnd in range(_MAX_ROUNDS + 1):
        start = np.flatnonzero(np.concatenate([[True], it_row[1:] != it_row[:-1]]))
        count = np.diff(np.append(start, it_row.size))
        urow = it_row[start]
        tot_k = np.add.reduceat(it_k, start, axis=0)
        abs_d = np.abs(it_d)
        tot_e = np.add.reduceat(abs_d, start, axis=0)
        ms[urow] = tot_k
        err[urow] = tot_e
        npan[urow] = count
        done = _converged(tot_k, tot_e, tol)
        too_many = count >= _MAX_PANELS
        if rnd == _MAX_ROUNDS:
            too_many[:] = True
        for j in np.flatnonzero(~done & too_many):
            rel = 0.5 * np.max(tot_e[j] / np.maximum(np.abs(tot_k[j]), tiny))
            why[urow[j]] = (f"no convergence: the quadrature's estimated relative error is "
                            f"{rel:.2g} after {count[j]} panels (an almost undamped resonance?)")
        active_row = ~done & ~too_many
        if not np.any(active_row):
            return
        row_of_item = np.repeat(np.arange(urow.size), count)
        act = active_row[row_of_item]
        budget = tol * np.maximum(np.abs(tot_k), tiny)
        bad = act & _worst_panels(abs_d, budget, row_of_item, start, count)
        # the next round's items, still sorted by row: a kept item once, a bisected
        # one as its two children, the items of finished rows dropped
        reps = np.where(bad, 2, act.astype(np.intp))
        kids = panels.split(it_panel[bad])                     # (m, 2)
        new_row = np.repeat(it_row, reps)
        new_panel = np.repeat(it_panel, reps)
        first = np.cumsum(reps) - reps                         # position of each item's first copy
        at = first[bad]
        child = np.concatenate([at, at + 1])
        new_panel[child] = np.concatenate([kids[:, 0], kids[:, 1]])
        _STATS["items"] = _STATS.get("items", 0) + child.size
        _STATS["rounds"] = rnd + 1
        ck, cd = _evaluate_items(model, rows, sym, panels, weights, signals, signals_of,
                                 track_varies, b_const, new_row[child], new_panel[child],
                                 n_o, n_v, work)
        it_k = np.repeat(it_k, reps, axis=0)
        it_d = np.repeat(it_d, reps, axis=0)
        it_k[child] = ck
        it_d[child] = cd
        it_row, it_panel = new_row, new_panel


def _worst_panels(abs_d, budget, row_of_item, start, count) -> np.ndarray:
    """The fewest panels of each row, largest errors first, whose bisection leaves
    the row's other panels within half its error budget.

    Items are sorted by row (``start``, ``count`` per row); ``abs_d`` (m, ...) the
    panels' error estimates, ``budget`` (rows, ...) the allowed error per component.
    A panel's key is its largest share of a component's budget; the sum of the
    keys left over bounds every component's left-over share.
    """
    m = abs_d.shape[0]
    key = (abs_d * (1.0 / budget)[row_of_item]).reshape(m, -1).max(axis=1)
    # by row, worst first: one float key (row + a decreasing function of key in [0, 1))
    frac = np.nan_to_num(key / (1.0 + key), nan=0.0, posinf=1.0)
    order = np.argsort(row_of_item + 0.999 * (1.0 - frac), kind="stable")
    srt = key[order]
    done = np.cumsum(srt)
    done -= np.repeat(done[start] - srt[start], count)           # within-row running sums
    total = np.repeat(done[start + count - 1], count)
    ok = total - done <= 0.5               # bisecting items 0..j leaves the rest <= 1/2
    prior = np.cumsum(ok) - ok             # bisect j iff no earlier j of its row is ok
    prior = prior - np.repeat(prior[start], count)
    out = np.zeros(m, dtype=bool)
    out[order[prior == 0]] = True
    return out


def _evaluate_items(model, rows, sym, panels, weights, signals, signals_of, track_varies,
                    b_const, item_row, item_panel, n_o, n_v, work):
    """K15 and K15 - G7 sums (m, n_o, n_v) of (row, panel) items: one dense block
    (15 nodes x the rows that need it) per distinct panel."""
    m = item_row.size
    out_k = np.empty((m, n_o, n_v))
    out_d = np.empty((m, n_o, n_v))
    uniq, inv = np.unique(item_panel, return_inverse=True)
    f_u, wk_u, wd_u = panels.nodes(uniq)
    terms_all = model.terms(f_u.T)                                 # (15, distinct panels)
    tables = None if track_varies else weights.tables(f_u, wk_u, wd_u, b_const)
    step = work.cap[1]
    outputs = weights.outputs
    order = np.lexsort((~sym[item_row], inv))                      # by panel, then symmetry
    bounds = np.flatnonzero(np.diff(inv[order]) != 0) + 1
    for grp in np.split(order, bounds):
        u = inv[grp[0]]
        terms = _panel_terms(terms_all, u)                         # (15, 1): as the dense pass
        wt = None if tables is None else {key: v[u:u + 1] for key, v in tables.items()}
        for symmetric in (True, False):
            sel_all = grp[sym[item_row[grp]] == symmetric]
            for start in range(0, sel_all.size, step):
                sel = sel_all[start:start + step]
                r = model.rows(rows[item_row[sel]])
                ws = work.resize(sel.size)
                _CURRENT.work = ws
                try:
                    with np.errstate(all="ignore"):
                        resp = model.responses(r, terms, symmetric, signals)
                        if wt is not None:
                            acc = _reduce_dense(resp, wt, signals_of, sel.size, 1, n_o, n_v, ws)
                        else:
                            fac = weights.factors(f_u[u][:, None], r["body.track_width"])
                            wkd = np.stack([wk_u[u], wd_u[u]], -1)[:, None]
                            acc = _reduce_factors(resp, {key: x[None] for key, x in fac.items()},
                                                  wkd[None], outputs, signals_of, sel.size, 1,
                                                  n_o, n_v)
                        del resp
                        out_k[sel] = acc[0, :, :, 0].transpose(2, 0, 1)
                        out_d[sel] = acc[0, :, :, 1].transpose(2, 0, 1)
                finally:
                    _CURRENT.work = None
                    ws.release(0)
    return out_k, out_d
