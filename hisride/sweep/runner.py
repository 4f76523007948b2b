"""Running a sweep on Dask: chunks of designs as tasks, one Parquet part per
chunk written as it arrives, merged at the end; resumable after any kill.

The sweep directory ``DIR``::

    .hisride-sweep        marker (JSON): the spec's digest, designs, chunk size,
                          evaluator, status "running" | "complete"
    spec.toml             the spec's text
    vehicle.toml          the vehicle the sweep starts from
    parts/part-NNNNNN.parquet   one per chunk (while running; removed once
                          results.parquet is durable)
    results.parquet       one row per design, sorted by design
    meta.json             version, vehicle, timings, workers, designs/s

Every file is written to a temporary name in its directory, fsynced, then
renamed over its final name (and the directory fsynced), so a sweep killed at
any instant (SIGKILL included) leaves complete parts only; ``resume=True``
computes the chunks whose parts are missing.  Chunk ``k`` always holds designs
``k * chunk_size`` to ``(k + 1) * chunk_size - 1`` and its designs are a pure
function of the spec (:func:`hisride.sweep.spec.designs`), so a resumed sweep
ends with the same table as an uninterrupted one, and so does a sweep on any
number of workers.

hisride writes only into a new or empty directory or a previous sweep, and
deletes only the files a sweep writes: a directory holding anything else is
refused and left untouched.  A sweep holds an exclusive lock (``flock``) on
its directory while it runs.

Running on several machines: start a scheduler and workers with the same
hisride installed (``dask scheduler`` on one host, ``dask worker
tcp://HOST:8786 --nthreads 1 --nworkers N`` on each; or any deployment of
Dask that gives an address), then ``hisride sweep SPEC.toml --out DIR
--scheduler tcp://HOST:8786``.  The workers need no shared file system: the
results stream back to the client, which writes DIR.  Start the workers with
``DASK_DISTRIBUTED__NANNY__PRE_SPAWN_ENVIRON__MALLOC_TRIM_THRESHOLD_=None`` in
their environment (the embedded cluster does the same): Dask's default trim
threshold makes the batched evaluator several times slower.  Identical tables
on other machines need the same versions of hisride, numpy and scipy (and
the same CPU family: the last bits of floating point may differ otherwise).
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import functools
import hashlib
import json
import logging
import math
import os
import platform
import re
import socket
import stat
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import ModelError, ParameterError
from .spec import SweepSpec, designs, load_spec, spec_digest

__all__ = ["run_sweep", "SweepSummary", "default_evaluator", "evaluator_name", "dask_client",
           "MARKER",
           "RESULTS", "PARTS", "MAX_WORKERS", "table_schema", "read_results"]

#: Marker file of a sweep directory.
MARKER = ".hisride-sweep"
_MARKER_KIND = "hisride sweep"
RESULTS = "results.parquet"
SPEC = "spec.toml"
META = "meta.json"
VEHICLE = "vehicle.toml"
PARTS = "parts"
#: Every name a sweep writes in its directory (and the only ones it deletes).
_OURS = (MARKER, SPEC, VEHICLE, META, RESULTS, PARTS)
_TMP = re.compile(r"\.(?:hisride-sweep|spec\.toml|vehicle\.toml|meta\.json|results\.parquet|"
                  r"part-\d{6,}\.parquet)\.tmp-[A-Za-z0-9_]+\Z")
_PART = re.compile(r"part-(\d{6,})\.parquet\Z")
_MARKER_MAX_BYTES = 65536
#: Most workers of an embedded cluster.
MAX_WORKERS = 512
#: Designs per chunk for an evaluator that names none (``evaluator.chunk_size``).
DEFAULT_CHUNK = 8192
#: A sweep aims at this many chunks at least (load balance), chunks permitting.
MIN_CHUNKS = 32
#: The BLAS / OpenMP thread variables set to 1 in the embedded cluster's workers.
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS", "BLIS_NUM_THREADS")
#: glibc malloc variables kept out of the embedded cluster's workers.  Dask sets
#: MALLOC_TRIM_THRESHOLD_=65536 by default; any fixed value turns off glibc's
#: dynamic mmap threshold, so that every temporary array above 128 kB is a fresh
#: mmap that page-faults: the batched evaluator ran 4x slower (measured).
_MALLOC_VARS = ("MALLOC_TRIM_THRESHOLD_",)
#: Dask's housekeeping on the embedded cluster (no dashboard to feed): the
#: workers' statistical profiler (a stack sample every 10 ms), the event-loop
#: tick (20 ms), the system monitor (0.5 s) and the nannies' memory checks
#: (0.1 s).  At their defaults an idle two-worker cluster burns 4.7 % of a core
#: in the client and 3.7 % in each worker, taken from the evaluation when the
#: workers fill the cores; with these 0.8 % and 0.3 % (measured).  The memory
#: limit is still enforced, once a second.
_QUIET = {"distributed.worker.profile.enabled": False,
          "distributed.admin.tick.interval": "1s",
          "distributed.admin.system-monitor.interval": "5s",
          "distributed.worker.memory.monitor-interval": "1s"}


@dataclasses.dataclass(frozen=True)
class SweepSummary:
    """What a sweep did.

    Attributes
    ----------
    designs : int
        Rows of ``results.parquet``.
    failed : int
        Rows with an ``error``.
    seconds : float
        Wall time of this run (cluster start-up, evaluation, merge).
    designs_per_s : float
        Designs evaluated by this run per second of ``seconds`` (a resumed
        run counts only the designs it computed).
    out : str
        The sweep directory.
    computed : int
        Designs evaluated by this run.
    workers : int
        Worker threads of the cluster (0 when nothing was left to compute).
    chunks : int
    resumed : bool
    """

    designs: int
    failed: int
    seconds: float
    designs_per_s: float
    out: str
    computed: int = 0
    workers: int = 0
    chunks: int = 0
    resumed: bool = False

    def as_dict(self) -> dict:
        """The ``--json`` form: designs, failed, seconds, designs_per_s, out."""
        return {"designs": self.designs, "failed": self.failed, "seconds": self.seconds,
                "designs_per_s": self.designs_per_s, "out": self.out}


# --- the evaluator ---------------------------------------------------------------------

def default_evaluator(vehicle=None):
    """The evaluator a sweep of ``vehicle`` runs on: the batched
    :func:`hisride.sweep.batch.evaluate` for a half-car (or when ``vehicle`` is
    not given) and :func:`hisride.sweep.batch.car.evaluate_car` for a
    corner-form car (which hands the paths it does not batch to the reference),
    where they exist; else the reference per-design loop
    :func:`hisride.sweep.reference.evaluate_reference`."""
    from .reference import evaluate_reference
    try:
        from .batch import evaluate
        from .batch.car import evaluate_car
    except ImportError as err:
        if err.name not in (f"{__package__}.batch", "batch", f"{__package__}.batch.car"):
            raise                 # batch exists but an import inside it failed: a bug
        return evaluate_reference
    if vehicle is not None:
        from ..params import Vehicle
        if not isinstance(vehicle, Vehicle):
            return evaluate_car
    return evaluate


def evaluator_name(evaluator) -> str:
    """``module.qualname`` of an evaluator (recorded, and checked on resume)."""
    mod = getattr(evaluator, "__module__", None)
    name = getattr(evaluator, "__qualname__", None)
    if mod and name:
        return f"{mod}.{name}"
    return repr(evaluator)


def _chunk_size(evaluator, n: int) -> int:
    preferred = getattr(evaluator, "chunk_size", DEFAULT_CHUNK)
    if isinstance(preferred, bool) or not isinstance(preferred, int) or preferred < 1:
        preferred = DEFAULT_CHUNK
    return max(1, min(preferred, math.ceil(n / MIN_CHUNKS)))


# --- the table -------------------------------------------------------------------------

def table_schema(spec: SweepSpec):
    """The pyarrow schema of ``results.parquet`` (and of every part)."""
    import pyarrow as pa
    fields = [pa.field("design", pa.int64(), nullable=False)]
    fields += [pa.field(name, pa.float64(), nullable=False) for name in spec.names]
    fields += [pa.field(name, pa.float64()) for name in spec.output_columns]
    fields += [pa.field(name, pa.float64()) for name in ("roll_stiffness", "bounce_stiffness",
                                                         "error_estimate")]
    fields.append(pa.field("error", pa.string()))
    return pa.schema(fields, metadata={b"hisride": json.dumps(
        {"version": __version__, "spec_digest": spec_digest(spec)}).encode()})


#: Parquet options of the parts and the table: dictionary encoding for the
#: error strings only (on continuous floats pyarrow builds a dictionary, finds
#: it useless and falls back: 40 % of the write and 80 % of the read of a
#: 2^20-row table, measured).
_PARQUET = {"use_dictionary": ["error"]}


def _arrow_table(spec: SweepSpec, start: int, values: np.ndarray, res):
    import pyarrow as pa
    n = len(values)
    if len(res.error) != n:
        raise ModelError(f"the evaluator returned {len(res.error)} rows for {n} designs")
    arrays = [pa.array(np.arange(start, start + n, dtype=np.int64))]
    arrays += [pa.array(np.ascontiguousarray(values[:, j], dtype=float))
               for j in range(values.shape[1])]
    for name in spec.output_columns + ("roll_stiffness", "bounce_stiffness"):
        if name not in res.columns:
            raise ModelError(f"the evaluator returned no column {name!r}")
        col = np.asarray(res.columns[name], dtype=float)
        if col.shape != (n,):
            raise ModelError(f"the evaluator's column {name!r} has shape {col.shape}, not "
                             f"({n},)")
        arrays.append(pa.array(col, from_pandas=True))     # NaN (a failed row): null
    arrays.append(pa.array(np.asarray(res.error_estimate, dtype=float), from_pandas=True))
    arrays.append(pa.array([None if e is None else str(e) for e in res.error], pa.string()))
    return pa.Table.from_arrays(arrays, schema=table_schema(spec))


@contextlib.contextmanager
def _one_thread():
    """BLAS pools at one thread where threadpoolctl is installed (a remote
    cluster's workers may not have the environment the embedded one sets)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    with threadpool_limits(1):
        yield


def _run_chunk(spec: SweepSpec, k: int, size: int, evaluator, out: str | None = None):
    """The task: chunk ``k``'s designs generated here, evaluated, and encoded as
    its Parquet part; returns (k, rows, the part's bytes).  With ``out`` (the
    embedded cluster, whose workers share the client's file system) the worker
    writes the part into ``out`` itself, atomically and durably as the client
    would, and returns no bytes: the client, which shares the cores with the
    workers, then neither receives nor writes them."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    start = k * size
    stop = min(spec.n_designs, start + size)
    values = designs(spec, start, stop)
    with _one_thread(), np.errstate(all="ignore"):
        res = evaluator(spec.base(), spec.paths, values, spec.speeds, spec.outputs,
                        spec.band_hz, spec.road)
    table = _arrow_table(spec, start, values, res)
    if out is not None:
        _atomic(_part(Path(out), k), lambda tmp: pq.write_table(table, tmp, **_PARQUET))
        return k, table.num_rows, None
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, **_PARQUET)
    return k, table.num_rows, sink.getvalue().to_pybytes()


def read_results(out):
    """``results.parquet`` of the sweep directory ``out`` as a pyarrow Table."""
    import pyarrow.parquet as pq
    return pq.read_table(Path(out) / RESULTS)


# --- durable files ---------------------------------------------------------------------

def _fsync_dir(d: Path) -> None:
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:          # some file systems cannot sync a directory
        pass
    finally:
        os.close(fd)


def _atomic(path: Path, write) -> None:
    """``write(tmp)`` to a temporary file next to ``path``, fsync it, rename it
    over ``path``, fsync the directory."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_text(path: Path, text: str) -> None:
    _atomic(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def _write_json(path: Path, obj) -> None:
    _write_text(path, json.dumps(obj, indent=1, allow_nan=False) + "\n")


# --- the directory ---------------------------------------------------------------------

def _read_marker(d: Path) -> dict | None:
    from ..publish import read_marker_file
    return read_marker_file(d / MARKER, _MARKER_KIND, _MARKER_MAX_BYTES)


def _foreign(d: Path) -> list:
    """Entries of the sweep directory ``d`` that no sweep writes."""
    out = []
    for entry in sorted(os.listdir(d)):
        mode = (d / entry).lstat().st_mode
        if entry == PARTS:
            if not stat.S_ISDIR(mode):
                out.append(entry)
                continue
            for sub in sorted(os.listdir(d / PARTS)):
                if not ((_PART.match(sub) or _TMP.match(sub))
                        and stat.S_ISREG((d / PARTS / sub).lstat().st_mode)):
                    out.append(f"{PARTS}/{sub}")
        elif not ((entry in _OURS or _TMP.match(entry)) and stat.S_ISREG(mode)):
            out.append(entry)
    return out


def check_out_dir(out, what: str, example: str, has_marker, foreign, marker: str,
                  fresh=lambda entries: False, links: bool = True) -> tuple:
    """(directory, shown name) of ``--out``: new, empty or a previous ``what``
    of hisride's; refused, and untouched, otherwise.

    ``has_marker(d)`` says whether ``d`` carries a valid ``marker``,
    ``foreign(d)`` lists the entries no ``what`` writes, and ``fresh(entries)``
    accepts an unmarked directory left by a run killed on its first write;
    ``links`` False refuses a symbolic link as the directory.
    """
    shown = os.fspath(out) if isinstance(out, (str, os.PathLike)) else None
    if not shown or "\0" in shown:
        raise ParameterError("--out", out, f"must name a directory, e.g. {example}")
    d = Path(shown)
    if (d.is_symlink() and not links) or (d.exists() and not d.is_dir()):
        raise ParameterError("--out", shown, "exists and is not a directory")
    parent = Path(os.path.abspath(shown)).parent
    if not d.exists():
        if not parent.is_dir():
            raise ParameterError("--out", shown, f"parent directory {parent} does not exist")
        return d, shown
    try:
        entries = os.listdir(d)
    except OSError as err:
        raise ParameterError("--out", shown, f"cannot be read ({err.strerror})") from None
    if not entries:
        return d, shown
    if not has_marker(d):
        if fresh(entries):
            return d, shown
        raise ParameterError("--out", shown, f"is a non-empty directory that is not a hisride "
                             f"{what} (it has no {marker}); give a new or empty directory, or "
                             f"a previous {what}")
    bad = foreign(d)
    if bad:
        more = f" and {len(bad) - 1} more" if len(bad) > 1 else ""
        raise ParameterError("--out", shown, f"holds {bad[0]!r}{more}, which is not part "
                             f"of a hisride {what}; move it away or give another directory")
    return d, shown


def _check_out(out) -> tuple:
    """(directory, shown name), the directory new, empty or a sweep's."""
    return check_out_dir(out, "sweep", "sweep-out", lambda d: _read_marker(d) is not None,
                         _foreign, MARKER,
                         fresh=lambda entries: all(e.startswith(f"{MARKER}.tmp-")
                                                   for e in entries))


@contextlib.contextmanager
def _locked(d: Path, shown: str):
    """An exclusive flock on the directory while the sweep runs (released by the
    kernel when the process dies); skipped where the file system has none."""
    try:
        import fcntl
    except ImportError:          # not POSIX
        yield
        return
    fd = os.open(d, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise ParameterError("--out", shown, "is in use by another hisride sweep "
                                     "(its directory is locked); wait for it or give "
                                     "another directory") from None
            # EBADF / ENOLCK / EOPNOTSUPP: a file system without flock on directories
        yield
    finally:
        os.close(fd)


def _clear(d: Path) -> None:
    """Delete what a sweep wrote in ``d`` (only those names), the marker last."""
    _remove_parts(d)
    for entry in os.listdir(d):
        if entry in (SPEC, VEHICLE, META, RESULTS) or _TMP.match(entry):
            with contextlib.suppress(FileNotFoundError):
                (d / entry).unlink()
    with contextlib.suppress(FileNotFoundError):
        (d / MARKER).unlink()
    _fsync_dir(d)


def _remove_parts(d: Path) -> None:
    parts = d / PARTS
    if not parts.is_dir() or parts.is_symlink():
        return
    for sub in os.listdir(parts):
        if _PART.match(sub) or _TMP.match(sub):
            with contextlib.suppress(FileNotFoundError):
                (parts / sub).unlink()
    with contextlib.suppress(OSError):
        parts.rmdir()
    _fsync_dir(d)


def _part(d: Path, k: int) -> Path:
    return d / PARTS / f"part-{k:06d}.parquet"


def _done_chunks(d: Path, spec: SweepSpec, n_chunks: int, size: int) -> set:
    """Chunks whose part is present and whole (its rows and schema checked);
    temporary files of a killed run and unreadable parts are removed."""
    import pyarrow.parquet as pq
    parts = d / PARTS
    done = set()
    if not parts.is_dir():
        return done
    schema = table_schema(spec)
    for sub in os.listdir(parts):
        p = parts / sub
        if _TMP.match(sub):
            p.unlink()
            continue
        m = _PART.match(sub)
        if not m:
            continue
        k = int(m.group(1))
        rows = min(spec.n_designs, (k + 1) * size) - k * size
        try:
            meta = pq.read_metadata(p)
            ok = k < n_chunks and meta.num_rows == rows and meta.schema.to_arrow_schema() \
                .remove_metadata().equals(schema.remove_metadata())
        except (OSError, ValueError):
            ok = False
        if ok:
            done.add(k)
        else:
            p.unlink()
    return done


def _check_resume(marker: dict, digest: str, name: str, chunk_size, shown: str) -> int:
    """The chunk size of the sweep to resume, after checking it is this one."""
    if marker.get("spec_digest") != digest:
        raise ParameterError("--resume", shown, "the spec differs from the one of the sweep in "
                             "this directory (its digest does not match); resume with the "
                             "same spec and vehicle, or give another directory")
    if marker.get("evaluator") != name:
        raise ParameterError("--resume", shown, f"the sweep there was computed by "
                             f"{marker.get('evaluator')}, this run would use {name}; resume "
                             "with the same evaluator, or give another directory")
    if marker.get("hisride_version") != __version__:
        raise ParameterError("--resume", shown, f"the sweep there was started by hisride "
                             f"{marker.get('hisride_version')}, this is {__version__}; give "
                             "another directory")
    if marker.get("code_digest") != code_digest():
        raise ParameterError("--resume", shown, "hisride's code has changed since the sweep "
                             "there started (its source digest differs), so the table would "
                             "not be identical; start over in another directory")
    size = marker.get("chunk_size")
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise ParameterError("--resume", shown, f"{MARKER} is damaged (chunk_size = "
                             f"{size!r}); give another directory")
    if chunk_size is not None and chunk_size != size:
        raise ParameterError("chunk_size", chunk_size, f"must be the chunk size of the sweep "
                             f"being resumed, {size} (or None)")
    return size


def _marker(spec, digest, name, size, n_chunks, status, started) -> dict:
    return {"kind": _MARKER_KIND, "hisride_version": __version__, "spec_digest": digest,
            "designs": spec.n_designs, "chunk_size": size, "chunks": n_chunks,
            "evaluator": name, "code_digest": code_digest(), "status": status,
            "started": started, "pid": os.getpid(),
            "host": socket.gethostname()}


# --- the cluster -----------------------------------------------------------------------

def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _check_workers(workers, scheduler) -> None:
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) \
                or not 1 <= workers <= MAX_WORKERS:
            raise ParameterError("--workers", workers, f"must be an integer 1 <= N <= "
                                 f"{MAX_WORKERS} (default: the cores, {_cores()})")
        if scheduler is not None:
            raise ParameterError("--workers", workers, "cannot be combined with --scheduler "
                                 "(the cluster at the address has its own workers)")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ParameterError("--scheduler", scheduler, "must be a Dask scheduler address, "
                             "e.g. tcp://host:8786")


@contextlib.contextmanager
def dask_client(workers=None, scheduler=None):
    """``with dask_client(workers, scheduler) as (client, threads)``: a client of
    the cluster at ``scheduler``, else of an embedded LocalCluster of
    ``workers`` (default: the cores) single-threaded processes, one BLAS thread
    each and without Dask's malloc trim threshold (see :data:`_MALLOC_VARS`);
    ``threads`` counts the cluster's worker threads."""
    _check_workers(workers, scheduler)
    import dask
    from dask.distributed import Client, LocalCluster
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as err:
            raise ParameterError("--scheduler", scheduler, f"cannot be reached "
                                 f"({' '.join(str(err).split()) or type(err).__name__})") \
                from None
        try:
            try:
                client.wait_for_workers(1, timeout=60)
            except (TimeoutError, OSError):
                raise ParameterError("--scheduler", scheduler, "has no workers (none joined "
                                     "within 60 s)") from None
            info = client.scheduler_info(n_workers=-1) \
                if "n_workers" in _params(client.scheduler_info) else client.scheduler_info()
            threads = sum(w.get("nthreads", 1) for w in info.get("workers", {}).values())
            _warm_up(client, scheduler)
            yield client, max(1, threads)
        finally:
            client.close()
        return
    n = workers or _cores()
    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    env.update({k: "1" for k in _THREAD_VARS})
    env.update({k: None for k in _MALLOC_VARS})
    # The nannies copy os.environ into every worker they spawn (and restart),
    # and an earlier cluster of this process left its MALLOC_TRIM_THRESHOLD_ there.
    saved = {k: os.environ.pop(k) for k in _MALLOC_VARS if k in os.environ}
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": env, **_QUIET}):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
            try:
                with Client(cluster) as client:
                    _warm_up(client, None)
                    yield client, n
            finally:
                cluster.close()
    finally:
        os.environ.update(saved)


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 (hex) of hisride's Python sources: a sweep is resumed, and run on
    workers, only by the same code (the table would not be identical otherwise)."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode() + b"\0")
        h.update(hashlib.sha256(p.read_bytes()).digest())
    return h.hexdigest()


def _import_hisride() -> str:
    import importlib
    return importlib.import_module("hisride.sweep.runner").code_digest()


def _warm_up(client, scheduler) -> None:
    """Import hisride on every worker now (seconds each, in parallel), so that the
    first chunks' timings are the evaluation's; a worker without hisride (or
    with other code) is named here rather than failing every chunk."""
    try:
        digests = client.run(_import_hisride)
    except ImportError as err:
        raise ParameterError("--scheduler", scheduler, f"has workers that cannot import "
                             f"hisride ({err}); install the same hisride there") from None
    other = [w for w, dig in digests.items() if dig != code_digest()]
    if other:
        raise ParameterError("--scheduler", scheduler, f"has workers ({other[0]}"
                             f"{f' and {len(other) - 1} more' if len(other) > 1 else ''}) "
                             f"running other hisride code than this client ({__version__}); "
                             "install the same hisride there")


def _params(func) -> tuple:
    import inspect
    try:
        return tuple(inspect.signature(func).parameters)
    except (TypeError, ValueError):
        return ()


def _progress(total, initial, enabled):
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, unit="design", unit_scale=total >= 10_000,
                desc="hisride sweep", file=sys.stderr, disable=not enabled, smoothing=0.1,
                mininterval=0.5, dynamic_ncols=True)


def _compute(client, threads, spec, d, todo, size, evaluator, bar, local: bool) -> int:
    """Run the chunks ``todo`` (at most a few per worker in flight), each part
    written as it arrives (by the worker itself on a ``local`` cluster);
    returns the designs computed."""
    from dask.distributed import as_completed
    pending = iter(todo)
    window = max(4, 2 * threads)
    ac = as_completed()
    where = {}

    def submit(k):
        fut = client.submit(_run_chunk, spec, k, size, evaluator, str(d) if local else None,
                            retries=2, pure=False,
                            key=f"hisride-sweep-chunk-{k}-{os.urandom(4).hex()}")
        where[fut.key] = k
        ac.add(fut)

    for _ in range(window):
        k = next(pending, None)
        if k is None:
            break
        submit(k)
    computed = 0
    for fut in ac:
        k = where.pop(fut.key)
        try:
            got, rows, part = fut.result()
        except Exception as err:   # the task failed on every retry (a bug, or no memory)
            first, last = k * size, min(spec.n_designs, (k + 1) * size) - 1
            raise ModelError(f"chunk {k} (designs {first}-{last}) failed after 2 retries: "
                             f"{type(err).__name__}: {' '.join(str(err).split())}; the chunks "
                             "written are kept, rerun with --resume") from None
        fut.release()
        if part is not None:
            _atomic(_part(d, got), lambda tmp, b=part: Path(tmp).write_bytes(b))
        computed += rows
        bar.update(rows)
        del part
        k = next(pending, None)
        if k is not None:
            submit(k)
    return computed


def _merge(d: Path, spec: SweepSpec, n_chunks: int) -> int:
    """Stream the parts, in design order, into ``results.parquet``; returns the
    failed rows."""
    import pyarrow.parquet as pq
    schema = table_schema(spec)
    failed = 0

    def write(tmp):
        nonlocal failed
        with pq.ParquetWriter(tmp, schema, **_PARQUET) as w:
            for k in range(n_chunks):
                t = pq.read_table(_part(d, k), schema=schema)
                failed += t.num_rows - t.column("error").null_count
                w.write_table(t)

    _atomic(d / RESULTS, write)
    return failed


def _failed_in(path: Path) -> int:
    import pyarrow.parquet as pq
    t = pq.read_table(path, columns=["error"])
    return t.num_rows - t.column("error").null_count


def _versions() -> dict:
    out = {"python": platform.python_version()}
    for mod in ("numpy", "scipy", "dask", "distributed", "pyarrow"):
        with contextlib.suppress(Exception):
            out[mod] = __import__(mod).__version__
    return out


def run_sweep(spec, out, workers=None, scheduler=None, resume: bool = False, evaluator=None,
              progress: bool = True, chunk_size=None) -> SweepSummary:
    """Run the sweep ``spec`` into the directory ``out`` (see the module docstring).

    Parameters
    ----------
    spec : SweepSpec or path-like
        A parsed spec, or the path of a spec file.
    out : path-like
        The sweep directory: new, empty, or a previous sweep (a complete one is
        replaced; an unfinished one needs ``resume``).
    workers : int, optional
        Processes of the embedded LocalCluster (default: the cores).
    scheduler : str, optional
        Address of an existing Dask scheduler instead (``tcp://host:8786``).
    resume : bool
        Continue the sweep in ``out``: refused unless it is the same spec (by
        :func:`~hisride.sweep.spec.spec_digest`), evaluator and hisride
        version; only the missing chunks are computed.
    evaluator : callable, optional
        ``evaluator(base, paths, values, speeds, outputs, band_hz, road)`` ->
        :class:`~hisride.sweep.reference.BatchResult` (default
        :func:`default_evaluator`); it must be importable by the workers.
    progress : bool
        A progress bar on stderr (designs/s and time left).
    chunk_size : int, optional
        Designs per task (default: ``evaluator.chunk_size``, or 8192, and at
        least 32 chunks when there are designs enough).  Fixed for the life of
        a sweep: a resumed sweep keeps its own.

    Returns
    -------
    SweepSummary

    Raises
    ------
    ParameterError
        A bad ``out`` (a file, a non-empty directory that is not a sweep, one
        holding other files, locked by a running sweep, an unfinished sweep
        without ``resume``), a refused resume, bad ``workers``/``scheduler``.
    ModelError
        A chunk failed on every retry (the parts written are kept).
    """
    t0 = time.perf_counter()
    started = time.time()
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec)
    _check_workers(workers, scheduler)
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(
            chunk_size, int) or chunk_size < 1):
        raise ParameterError("chunk_size", chunk_size, "must be an integer >= 1 (or None)")
    evaluator = default_evaluator(spec.base()) if evaluator is None else evaluator
    if not callable(evaluator):
        raise ParameterError("evaluator", evaluator, "must be callable (see "
                             "hisride.sweep.reference.evaluate_reference)")
    name = evaluator_name(evaluator)
    digest = spec_digest(spec)
    d, shown = _check_out(out)
    created = not d.exists()
    d.mkdir(exist_ok=True)
    try:
        return _run_locked(spec, d, shown, workers, scheduler, resume, evaluator, name,
                           digest, progress, chunk_size, t0, started)
    except BaseException:
        if created:                        # nothing written yet: leave no empty directory
            with contextlib.suppress(OSError):
                d.rmdir()
        raise


def _run_locked(spec, d, shown, workers, scheduler, resume, evaluator, name, digest, progress,
                chunk_size, t0, started) -> SweepSummary:
    n = spec.n_designs
    with _locked(d, shown):
        _check_out(d)                      # again, under the lock
        marker = _read_marker(d)
        complete = marker is not None and marker.get("status") == "complete" \
            and (d / RESULTS).is_file()
        resumed = marker is not None and resume
        if resumed:
            size = _check_resume(marker, digest, name, chunk_size, shown)
            n_chunks = math.ceil(n / size)
            if complete:                   # nothing left: report the finished sweep
                _remove_parts(d)
                return SweepSummary(designs=n, failed=_failed_in(d / RESULTS),
                                    seconds=time.perf_counter() - t0, designs_per_s=0.0,
                                    out=str(d), chunks=n_chunks, resumed=True)
            done = _done_chunks(d, spec, n_chunks, size)
        else:
            if marker is not None and not complete:
                raise ParameterError("--out", shown, "holds an unfinished sweep; continue "
                                     "it with --resume (same spec), or remove it or give "
                                     "another directory")
            size = chunk_size or _chunk_size(evaluator, n)
            n_chunks = math.ceil(n / size)
            done = set()
        todo = [k for k in range(n_chunks) if k not in done]
        initial = sum(min(n, (k + 1) * size) - k * size for k in done)
        t_start = time.perf_counter()
        computed, threads = 0, 0
        t_compute = t_start
        # the cluster first: a previous sweep is replaced only once it can be
        with (dask_client(workers, scheduler) if todo else contextlib.nullcontext((None, 0))) \
                as (client, threads):
            if not resumed:
                if marker is not None:
                    _clear(d)              # the finished sweep there is replaced
                for entry in os.listdir(d):    # temporary files of a first marker write
                    if entry.startswith(f"{MARKER}.tmp-"):
                        (d / entry).unlink()
                _write_json(d / MARKER, _marker(spec, digest, name, size, n_chunks,
                                                "running", started))
            if not (d / SPEC).is_file():
                _write_text(d / SPEC, spec.text)
            if not (d / VEHICLE).is_file():
                from ..car.io import to_toml
                _write_text(d / VEHICLE, to_toml(spec.base()))
            (d / PARTS).mkdir(exist_ok=True)
            if todo:
                with _progress(n, initial, progress) as bar:
                    t_compute = time.perf_counter()
                    computed = _compute(client, threads, spec, d, todo, size, evaluator, bar,
                                        local=scheduler is None)
        t_merge = time.perf_counter()
        failed = _merge(d, spec, n_chunks)
        t_end = time.perf_counter()
        seconds = t_end - t0
        rate = computed / seconds if seconds > 0 else 0.0
        meta = {"hisride_version": __version__, "vehicle": spec.vehicle,
                "vehicle_source": spec.vehicle_source,
                "vehicle_name": spec.vehicle_data.get("name"), "spec_digest": digest,
                "designs": n, "failed": failed, "parameters": list(spec.names),
                "columns": list(spec.columns), "sample": {"kind": spec.kind, "n": spec.n,
                                                          "seed": spec.seed},
                "chunks": n_chunks, "chunk_size": size, "evaluator": name,
                "code_digest": code_digest(),
                "cluster": scheduler if scheduler is not None else "local",
                "workers": threads, "resumed": resumed, "designs_computed": computed,
                "seconds": seconds, "seconds_startup": t_compute - t_start,
                "seconds_compute": t_merge - t_compute, "seconds_merge": t_end - t_merge,
                "designs_per_s": rate,
                "designs_per_s_compute": computed / (t_merge - t_compute)
                if t_merge > t_compute else 0.0,
                "started": started, "finished": time.time(), "host": socket.gethostname(),
                "versions": _versions()}
        _write_json(d / META, meta)
        _write_json(d / MARKER, _marker(spec, digest, name, size, n_chunks, "complete",
                                        started))
        _remove_parts(d)
    return SweepSummary(designs=n, failed=failed, seconds=seconds, designs_per_s=rate,
                        out=str(d), computed=computed, workers=threads, chunks=n_chunks,
                        resumed=resumed)
