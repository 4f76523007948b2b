"""The sweep specification (``hisride sweep SPEC.toml``) and its designs.

The contract (issue 13)::

    vehicle = "typical"                  # a preset name, or a vehicle file (relative
                                         # paths: from the spec file's directory)
    speeds = [10.0, 30.0]                # m/s
    band_hz = [0.0, 20.0]                # optional, default 0-20 Hz
    outputs = ["bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left"]
    [road]                               # optional; default: the paper's average road
    c = 50e-8                            # (and w, sided, coherence: hisride.Road)
    w = 1.25
    [sample]
    kind = "sobol"                       # "grid" | "sobol" | "lhs" | "random"
    n = 4096                             # designs (per axis for "grid")
    seed = 1                             # optional, default 0
    [[parameters]]
    name = "gas_volume"
    path = "hydraulics.circuits[*].elements[2].accumulator.gas_volume"
    range = [2e-4, 4e-3]
    scale = "log"                        # "log" | "linear" (default)
    # path may be a list: one parameter setting several fields, e.g.
    # path = ["left.spring_stiffness", "right.spring_stiffness"]

Every refusal is a :class:`~hisride.errors.ParameterError` naming the field of
the spec (``parameters[0].path``, ``outputs[2]``, ``sample.kind``, ...).

The designs are a pure function of the spec: :func:`designs` gives rows
``start:stop`` of the same table whatever the slicing (Sobol' points by
``fast_forward``, random ones by advancing the PCG64 stream, grid points by
index arithmetic; a Latin hypercube is drawn whole, once per process), so a
sweep's chunks can be generated where they are evaluated.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import inspect
import json
import math
import os
import re
import warnings
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from .paths import expand, vehicle_dict

__all__ = ["SweepSpec", "Parameter", "SAMPLE_KINDS", "SCALES", "MAX_DESIGNS", "RESERVED",
           "parse_spec", "load_spec", "designs", "unit_designs", "from_unit", "spec_digest",
           "output_names", "known_outputs"]

#: How the designs are drawn (scipy.stats.qmc for sobol and lhs).
SAMPLE_KINDS = ("grid", "sobol", "lhs", "random")
#: How a parameter's range is spanned.
SCALES = ("log", "linear")
#: Most designs in one sweep (and the limit of scipy's Sobol' generator, 2^30).
MAX_DESIGNS = 2 ** 30
#: Column names a parameter may not take.
RESERVED = ("design", "roll_stiffness", "bounce_stiffness", "error", "error_estimate")
#: Band edges accepted besides 0 [Hz] (as ``hisride rms --band``).
BAND_RANGE = (1e-3, 1e3)
#: Largest spec file read [bytes].
MAX_SPEC_BYTES = 1024 * 1024
#: Most parameters of one sweep.
MAX_PARAMETERS = 64
#: Version of the design generation and of the table layout: part of the
#: digest, so that a sweep started by another scheme is never resumed.
SCHEME = "hisride-sweep-1"

_TOP_KEYS = ("vehicle", "speeds", "band_hz", "outputs", "road", "sample", "parameters")
_ROAD_KEYS = ("c", "w", "sided", "coherence")
_SAMPLE_KEYS = ("kind", "n", "seed")
_PARAMETER_KEYS = ("name", "path", "range", "scale")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}\Z")


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One swept parameter: a column ``name`` setting every field ``path``
    names (``[*]`` expanded; a tuple of paths sets all their fields) to values
    spanning ``low..high`` on ``scale``."""

    name: str
    path: str | tuple
    low: float
    high: float
    scale: str = "linear"

    @property
    def range(self) -> tuple:
        return (self.low, self.high)

    def as_dict(self) -> dict:
        path = list(self.path) if isinstance(self.path, tuple) else self.path
        return {"name": self.name, "path": path, "range": [self.low, self.high],
                "scale": self.scale}


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep spec (see the module docstring).

    Attributes
    ----------
    vehicle : str
        As the spec gives it (a preset name or a file path).
    vehicle_source : str
        The preset name, or the absolute path of the vehicle file.
    vehicle_data : dict
        The vehicle's parsed file (:func:`hisride.sweep.paths.vehicle_dict`):
        what the parameters' paths index, and what the sweep starts from.
    speeds : tuple of float
        [m/s], distinct.
    band_hz : (float, float)
    outputs : tuple of str
    road : hisride.Road
    kind : str
        One of :data:`SAMPLE_KINDS`.
    n : int
        Designs (``grid``: per axis, so ``n ** len(parameters)`` designs).
    seed : int
    parameters : tuple of Parameter
    text : str
        The spec's TOML text (written to the sweep directory as ``spec.toml``).
    source : str
        The spec file, or ``"<string>"``.
    """

    vehicle: str
    vehicle_source: str
    vehicle_data: dict
    speeds: tuple
    band_hz: tuple
    outputs: tuple
    road: object
    kind: str
    n: int
    seed: int
    parameters: tuple
    text: str = ""
    source: str = "<string>"

    @property
    def n_designs(self) -> int:
        """Rows of the sweep's table."""
        return self.n ** len(self.parameters) if self.kind == "grid" else self.n

    @property
    def names(self) -> tuple:
        """The parameters' column names."""
        return tuple(p.name for p in self.parameters)

    @property
    def paths(self) -> tuple:
        """The parameters' paths (as given, ``[*]`` unexpanded)."""
        return tuple(p.path for p in self.parameters)

    @property
    def output_columns(self) -> tuple:
        """``<output>@<speed:g>`` for every output at every speed."""
        return output_names(self.outputs, self.speeds)

    @property
    def columns(self) -> tuple:
        """The columns of ``results.parquet``, in order."""
        return (("design",) + self.names + self.output_columns
                + ("roll_stiffness", "bounce_stiffness", "error_estimate", "error"))

    def base(self):
        """The vehicle the sweep starts from (a Vehicle or a Car)."""
        from .paths import build
        return build(self.vehicle_data)

    def as_dict(self) -> dict:
        """The content that fixes the sweep's table (what :func:`spec_digest` hashes)."""
        road = {f.name: getattr(self.road, f.name) for f in dataclasses.fields(self.road)}
        return {"scheme": SCHEME, "vehicle": self.vehicle_data, "speeds": list(self.speeds),
                "band_hz": list(self.band_hz), "outputs": list(self.outputs), "road": road,
                "sample": {"kind": self.kind, "n": self.n, "seed": self.seed},
                "parameters": [p.as_dict() for p in self.parameters]}


def output_names(outputs, speeds) -> tuple:
    """``<output>@<speed:g>`` for every output at every speed (speed-major
    within each output: ``a@10, a@30, b@10, b@30``)."""
    return tuple(f"{o}@{s:g}" for o in outputs for s in speeds)


def known_outputs(vehicle) -> tuple:
    """The output names a sweep of ``vehicle`` can ask for: :data:`hisride.RMS_KEYS`
    for a half-car, :func:`hisride.car.ride.car_rms_keys` for a corner-form car."""
    from ..params import Vehicle
    if isinstance(vehicle, Vehicle):
        from ..ride import RMS_KEYS
        return tuple(RMS_KEYS)
    from ..car.ride import car_rms_keys
    return tuple(car_rms_keys(vehicle))


# --- parsing ---------------------------------------------------------------------------

def _number(value, field: str, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(field, value, allowed)
    try:
        x = float(value)
    except OverflowError:
        raise ParameterError(field, value, allowed) from None
    if not math.isfinite(x):
        raise ParameterError(field, value, allowed)
    return x


def _integer(value, field: str, lo: int, hi: int, allowed: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ParameterError(field, value, allowed)
    return int(value)


def _table(value, field: str, keys: tuple) -> dict:
    if not isinstance(value, dict):
        raise ParameterError(field, value, "must be a table")
    for key in value:
        if key not in keys:
            where = f"{field}.{key}" if field else key
            raise ParameterError(where, value[key], f"unknown key; {field or 'a sweep spec'} "
                                 f"has {', '.join(keys)}")
    return value


def _vehicle(value, base_dir: Path):
    """(vehicle, its source, its parsed dict)."""
    from ..car.io import PRESETS, load, preset
    allowed = (f"must be a preset name ({', '.join(PRESETS)}) or the path of a vehicle file "
               "(relative to the spec file)")
    if not isinstance(value, str) or not value or "\0" in value:
        raise ParameterError("vehicle", value, allowed)
    if value in PRESETS:
        v, source = preset(value), value
    else:
        path = Path(value).expanduser()
        if not path.is_absolute():
            path = base_dir / path
        source = os.path.abspath(path)
        if not os.path.exists(source):
            raise ParameterError("vehicle", value, f"{allowed}; {source} does not exist")
        try:
            v = load(source)
        except ParameterError as err:
            if err.field == "vehicle file":
                raise ParameterError("vehicle", value, err.allowed) from None
            raise ParameterError(f"vehicle {value}: {err.field}", err.value,
                                 err.allowed) from None
    return v, source, vehicle_dict(v)


def _band(value) -> tuple:
    lo_ok, hi_ok = BAND_RANGE
    allowed = (f"must be [low, high] with 0 <= low < high <= {hi_ok:g} [Hz], each edge 0 or "
               f">= {lo_ok:g}, e.g. [0.0, 20.0]")
    if not isinstance(value, list) or len(value) != 2:
        raise ParameterError("band_hz", value, allowed)
    lo, hi = (_number(x, "band_hz", allowed) for x in value)
    if not all(x == 0 or lo_ok <= x <= hi_ok for x in (lo, hi)) or not lo < hi:
        raise ParameterError("band_hz", value, allowed)
    return (lo, hi)


def _speeds(value) -> tuple:
    from ..ride import check_speeds
    from ..road import check_speed
    if not isinstance(value, list):
        raise ParameterError("speeds", value, "must be an array of speeds [m/s], e.g. "
                                              "[10.0, 30.0]")
    for i, s in enumerate(value):
        check_speed(s, f"speeds[{i}]")
    speeds = check_speeds(value, "speeds")
    shown = [f"{s:g}" for s in speeds]
    for i, text in enumerate(shown):
        if shown.index(text) != i:
            raise ParameterError("speeds", value, f"{speeds[shown.index(text)]!r} and "
                                 f"{speeds[i]!r} give the same column suffix @{text}; "
                                 "give speeds that differ in 6 significant digits")
    return speeds


def _outputs(value, known: tuple) -> tuple:
    allowed = f"must be an array of output names, among {', '.join(known)}"
    if not isinstance(value, list) or not value:
        raise ParameterError("outputs", value, allowed)
    for i, o in enumerate(value):
        if not isinstance(o, str) or o not in known:
            raise ParameterError(f"outputs[{i}]", o, f"unknown output; the vehicle has "
                                 f"{', '.join(known)}")
        if value.index(o) != i:
            raise ParameterError(f"outputs[{i}]", o, "is given twice")
    return tuple(value)


def _road(value):
    from ..road import Road
    if value is None:
        return Road()
    value = _table(value, "road", _ROAD_KEYS)
    try:
        return Road(**value)
    except ParameterError as err:   # "Road.c = ..." -> "road.c = ..."
        raise ParameterError(f"road.{err.field.rsplit('.', 1)[-1]}", err.value,
                             err.allowed) from None
    except TypeError:   # e.g. a string where a number belongs, refused by Road's checks
        raise ParameterError("road", value, "must hold numbers c, w and strings sided, "
                                            "coherence (hisride.Road)") from None


def _sample(value, n_parameters: int) -> tuple:
    if value is None:
        raise ParameterError("sample", value, "missing; give [sample] with kind and n")
    value = _table(value, "sample", _SAMPLE_KEYS)
    kind = value.get("kind", "sobol")
    if kind not in SAMPLE_KINDS:
        raise ParameterError("sample.kind", kind, f"unknown sample kind; must be one of "
                             f"{', '.join(map(repr, SAMPLE_KINDS))}")
    if "n" not in value:
        raise ParameterError("sample.n", None, "missing; the number of designs (per axis "
                             "for kind = 'grid')")
    if kind == "grid":
        n = _integer(value["n"], "sample.n", 2, MAX_DESIGNS, "must be an integer >= 2 "
                     "(grid points per axis)")
        if n_parameters and n ** n_parameters > MAX_DESIGNS:
            raise ParameterError("sample.n", n, f"gives {n}^{n_parameters} designs, more than "
                                 f"{MAX_DESIGNS} (2^30)")
    else:
        n = _integer(value["n"], "sample.n", 1, MAX_DESIGNS,
                     f"must be an integer 1 <= n <= {MAX_DESIGNS} (2^30)")
    seed = _integer(value.get("seed", 0), "sample.seed", 0, 2 ** 63 - 1,
                    "must be an integer >= 0")
    return kind, n, seed


def _parameters(value, data: dict) -> tuple:
    if not isinstance(value, list) or not value:
        raise ParameterError("parameters", value, "missing; give at least one [[parameters]] "
                             "table with name, path, range")
    if len(value) > MAX_PARAMETERS:
        raise ParameterError("parameters", f"{len(value)} tables",
                             f"at most {MAX_PARAMETERS} parameters")
    out, names, fields = [], {}, {}
    for i, p in enumerate(value):
        f = f"parameters[{i}]"
        p = _table(p, f, _PARAMETER_KEYS)
        for key in ("name", "path", "range"):
            if key not in p:
                raise ParameterError(f"{f}.{key}", None, "missing; a parameter has name, "
                                     "path, range and optionally scale")
        name = p["name"]
        if not isinstance(name, str) or not _NAME.match(name):
            raise ParameterError(f"{f}.name", name, "must be an identifier (letters, digits, "
                                 "_; at most 64 characters), e.g. 'gas_volume'")
        if name in RESERVED:
            raise ParameterError(f"{f}.name", name, f"is a column of the table already "
                                 f"({', '.join(RESERVED)}); choose another name")
        if name in names:
            raise ParameterError(f"{f}.name", name, f"duplicate name (also "
                                 f"parameters[{names[name]}].name)")
        names[name] = i
        try:
            concrete = expand(data, p["path"])
        except ParameterError as err:
            raise ParameterError(f"{f}.path", err.value, err.allowed) from None
        for c in concrete:
            if c in fields:
                raise ParameterError(f"{f}.path", p["path"], f"sets {c}, which "
                                     f"parameters[{fields[c]}] sets too")
            fields[c] = i
        scale = p.get("scale", "linear")
        if scale not in SCALES:
            raise ParameterError(f"{f}.scale", scale, "must be 'log' or 'linear'")
        rng = p["range"]
        allowed = "must be [low, high], two finite numbers with low < high"
        if not isinstance(rng, list) or len(rng) != 2:
            raise ParameterError(f"{f}.range", rng, allowed)
        lo, hi = (_number(x, f"{f}.range", allowed) for x in rng)
        if not lo < hi:
            raise ParameterError(f"{f}.range", rng, f"is empty; {allowed}")
        if scale == "log" and not lo > 0:
            raise ParameterError(f"{f}.range", rng, "must lie above 0 for scale = 'log' "
                                 "(a log range cannot include 0 or negative values); use "
                                 "scale = 'linear' or a positive low edge")
        path = tuple(p["path"]) if isinstance(p["path"], list) else p["path"]
        out.append(Parameter(name, path, lo, hi, scale))
    return tuple(out)


def parse_spec(text: str, source: str = "<string>", base_dir=None,
               extra_keys: tuple = ()) -> SweepSpec:
    """The :class:`SweepSpec` of the TOML ``text``.

    Parameters
    ----------
    text : str
    source : str
        Where the text came from, for messages.
    base_dir : path-like, optional
        Directory a relative vehicle path is read from (default: the current
        directory).
    extra_keys : tuple of str
        Top-level keys a caller reads itself (``objectives``, ``constraints``
        for optimisation); any other unknown key is refused.

    Raises
    ------
    ParameterError
        Naming the spec field: not TOML, an unknown key, a missing one, an
        unknown preset or vehicle file, bad speeds or band, an unknown output,
        an unknown sample kind, an unknown path, an empty range, a log range
        including 0 or negatives, a duplicate name.
    """
    from ..io import tomllib
    if not isinstance(text, str):
        raise ParameterError("sweep spec", source, "must be TOML text (a str)")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ParameterError("sweep spec", source, f"is not valid TOML ({err})") from None
    except (ValueError, RecursionError):
        raise ParameterError("sweep spec", source, "cannot be read as TOML") from None
    _table(data, "", _TOP_KEYS + tuple(extra_keys))
    for key in ("vehicle", "speeds", "outputs"):
        if key not in data:
            raise ParameterError(key, None, "missing; a sweep spec has vehicle, speeds, "
                                 "outputs, [sample] and [[parameters]]")
    base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    vehicle, vsource, vdata = _vehicle(data["vehicle"], base_dir)
    speeds = _speeds(data["speeds"])
    band = _band(data.get("band_hz", [0.0, 20.0]))
    outputs = _outputs(data["outputs"], known_outputs(vehicle))
    road = _road(data.get("road"))
    params = _parameters(data.get("parameters"), vdata)
    kind, n, seed = _sample(data.get("sample"), len(params))
    return SweepSpec(vehicle=data["vehicle"], vehicle_source=vsource, vehicle_data=vdata,
                     speeds=speeds, band_hz=band, outputs=outputs, road=road, kind=kind, n=n,
                     seed=seed, parameters=params, text=text, source=source)


def load_spec(path, extra_keys: tuple = ()) -> SweepSpec:
    """The :class:`SweepSpec` of the file ``path`` (a relative vehicle path is
    read from the spec file's directory)."""
    from ..io import read_vehicle_text
    name = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
    if not name:
        raise ParameterError("sweep spec", path, "must be the path of a TOML file")
    try:
        if os.path.isfile(name) and os.path.getsize(name) > MAX_SPEC_BYTES:
            raise ParameterError("sweep spec", name, f"must be at most {MAX_SPEC_BYTES} bytes")
        text = read_vehicle_text(name)   # regular file, bounded, UTF-8
    except ParameterError as err:
        raise ParameterError("sweep spec", name, err.allowed) from None
    return parse_spec(text, name, Path(os.path.abspath(name)).parent, extra_keys)


# --- the designs -----------------------------------------------------------------------

def _qmc_rng(seed: int) -> dict:
    """The keyword scipy.stats.qmc takes its generator by (``rng`` since scipy
    1.15, ``seed`` before), with an explicit PCG64 Generator: the same stream
    whatever the scipy version."""
    from scipy.stats import qmc
    gen = np.random.Generator(np.random.PCG64(seed))
    key = "rng" if "rng" in inspect.signature(qmc.Sobol.__init__).parameters else "seed"
    return {key: gen}


@functools.lru_cache(maxsize=2)
def _lhs(d: int, n: int, seed: int) -> np.ndarray:
    """The whole Latin hypercube (it is not generated by slices): drawn once per
    process and kept (n x d floats)."""
    from scipy.stats import qmc
    u = qmc.LatinHypercube(d, **_qmc_rng(seed)).random(n)
    u.setflags(write=False)
    return u


def unit_designs(kind: str, n: int, d: int, seed: int, start: int = 0,
                 stop: int | None = None) -> np.ndarray:
    """Rows ``start:stop`` of the designs in the unit cube [0, 1]^d
    (``grid``: ``n`` points per axis including both edges, the last axis
    fastest)."""
    total = n ** d if kind == "grid" else n
    stop = total if stop is None else stop
    if not 0 <= start <= stop <= total:
        raise ParameterError("designs", (start, stop), f"must satisfy 0 <= start <= stop <= "
                             f"{total}")
    count = stop - start
    if kind == "grid":
        idx = np.unravel_index(np.arange(start, stop, dtype=np.int64), (n,) * d)
        return np.column_stack(idx).astype(float) / (n - 1) if count else np.empty((0, d))
    if kind == "random":
        bitgen = np.random.PCG64(seed)
        bitgen.advance(start * d)         # one 64-bit draw per double
        return np.random.Generator(bitgen).random((count, d))
    if kind == "sobol":
        from scipy.stats import qmc
        sob = qmc.Sobol(d, scramble=True, **_qmc_rng(seed))
        if start:
            sob.fast_forward(start)
        with warnings.catch_warnings():   # "balance properties ... power of 2": known
            warnings.simplefilter("ignore")
            return sob.random(count)
    if kind == "lhs":
        return np.array(_lhs(d, n, seed)[start:stop])
    raise ParameterError("sample.kind", kind, f"must be one of {', '.join(SAMPLE_KINDS)}")


def designs(spec: SweepSpec, start: int = 0, stop: int | None = None) -> np.ndarray:
    """Rows ``start:stop`` (default all) of the sweep's designs, shape (rows, p):
    the parameters' values, in their order, mapped from the unit cube onto
    their ranges (``log``: uniform in log).  Deterministic: the same spec
    gives the same designs, and slices of the table are slices of it."""
    return from_unit(spec, unit_designs(spec.kind, spec.n, len(spec.parameters), spec.seed,
                                        start, stop))


def from_unit(spec: SweepSpec, u: np.ndarray) -> np.ndarray:
    """Points ``u`` of the unit cube, shape (rows, p), mapped onto the
    parameters' ranges (``log``: uniform in log; the cube's faces exactly on
    the range's edges)."""
    u = np.asarray(u, dtype=float)
    out = np.empty_like(u)
    for j, p in enumerate(spec.parameters):
        uj = u[:, j]
        if p.scale == "log":
            a, b = math.log(p.low), math.log(p.high)
            x = np.exp(a + uj * (b - a))
        else:
            x = p.low + uj * (p.high - p.low)
        x = np.clip(x, p.low, p.high)
        x[uj == 0.0] = p.low               # the box's corners exactly
        x[uj == 1.0] = p.high
        out[:, j] = x
    return out


def spec_digest(spec: SweepSpec) -> str:
    """SHA-256 (hex) of what fixes the sweep's table: the vehicle's content
    (not its file name), speeds, band, outputs, road, sample and parameters;
    comments and layout of the spec file do not count."""
    text = json.dumps(spec.as_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
