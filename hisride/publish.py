"""Publishing a report directory atomically, and never touching the user's files.

Used by :mod:`hisride.report` (half-cars) and :mod:`hisride.report_car`
(corner-form cars).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import re
import socket
import stat
import sys
import tempfile
import time
import warnings
from pathlib import Path

from . import __version__
from .errors import ParameterError

__all__ = ["MARKER", "prepare_out", "publish", "discard", "write_marker"]


# --- the output directory ------------------------------------------------------------
#
# A report directory carries MARKER, a small JSON file naming every file the
# report holds.  hisride writes only into a new or empty directory or over a
# previous report whose files are all named by its marker, and it deletes
# only files a marker names: a directory of the user's is never touched.
#
# Publishing: the report is built in a hidden sibling ``.DIR-xxxxxxxx`` (same
# file system, so renames are atomic) and swapped with DIR by
# renameat2(RENAME_EXCHANGE) (Linux >= 3.15, glibc >= 2.28): at every instant
# DIR is a complete report, the previous one or the new one.  A symlink DIR
# -> .DIR-xxxxxxxx swapped by os.replace would be atomic as well, but it
# changes what DIR is (rm -r, archivers, Windows and a previous version of
# hisride see a link, not the report), so DIR stays a real directory.  Where
# the exchange is unavailable (other systems, some network file systems) the
# fallback is two renames, DIR -> .DIR-old-xxxxxxxx then .DIR-xxxxxxxx ->
# DIR, with a window of one rename in which DIR is absent; the previous report
# is put back if the second rename fails.  Temporary directories of killed
# runs carry the marker (with the pid that made them) and are removed by the
# next run in the same parent directory.

#: Name of the marker file in every report directory.
MARKER = ".hisride-report"
_MARKER_KIND = "hisride report"
_MARKER_MAX_BYTES = 65536
#: Temporary directories older than this [s] are leftovers even when their
#: pid cannot be checked (another host on a shared file system).
_STALE_SECONDS = 24 * 3600


def _write_marker(d: Path, files) -> None:
    payload = {"kind": _MARKER_KIND, "hisride_version": __version__, "pid": os.getpid(),
               "host": socket.gethostname(), "created": time.time(), "files": sorted(files)}
    (d / MARKER).write_text(json.dumps(payload, indent=1) + "\n", encoding="utf-8")


def read_marker_file(p: Path, kind: str, max_bytes: int) -> dict | None:
    """The JSON object in the marker file ``p`` when it is a regular file of at
    most ``max_bytes`` whose ``kind`` is ``kind``; None otherwise (a symlink,
    a directory, a foreign or broken file are never ours)."""
    try:
        st = p.lstat()
        if not stat.S_ISREG(st.st_mode) or st.st_size > max_bytes:
            return None
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("kind") != kind:
        return None
    return data


def _read_marker(d: Path) -> dict | None:
    """The marker of directory ``d``, or None when it has none (or not ours)."""
    data = read_marker_file(d / MARKER, _MARKER_KIND, _MARKER_MAX_BYTES)
    if data is None:
        return None
    files = data.get("files")
    if not isinstance(files, list) or not all(isinstance(f, str) and f and "/" not in f
                                              and f not in (".", "..") for f in files):
        return None
    return data


def _foreign(d: Path, marker: dict | None) -> list:
    """Entries of ``d`` that hisride did not write (by ``marker``)."""
    ours = set(marker["files"]) | {MARKER} if marker else set()
    out = []
    for entry in sorted(os.listdir(d)):
        if entry not in ours or not stat.S_ISREG((d / entry).lstat().st_mode):
            out.append(entry)
    return out


def _check_replaceable(out: Path, shown: str) -> None:
    """Refuse an existing ``out`` that is neither empty nor a previous report."""
    try:
        entries = os.listdir(out)
    except OSError as err:
        raise ParameterError("--out", shown, f"cannot be read ({err.strerror})") from None
    if not entries:
        return
    marker = _read_marker(out)
    if marker is None:
        raise ParameterError("--out", shown, f"is a non-empty directory that is not a hisride "
                             f"report (it has no {MARKER}); give a new or empty directory or "
                             "a previous report, which is replaced")
    foreign = _foreign(out, marker)
    if foreign:
        more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
        raise ParameterError("--out", shown, f"holds {foreign[0]!r}{more}, which is not part "
                             "of the previous hisride report there; move it away or give "
                             "another directory")


def _remove_report(d: Path, marker: dict | None) -> bool:
    """Delete the files ``marker`` names in ``d``, the marker, then ``d`` if it is
    empty; True when ``d`` is gone.  Nothing else is ever deleted."""
    names = list(marker["files"]) if marker else []
    for name in names + [MARKER]:
        p = d / name
        with contextlib.suppress(FileNotFoundError):
            if stat.S_ISREG(p.lstat().st_mode):
                p.unlink()
    try:
        d.rmdir()
    except OSError:
        return False
    return True


def _pid_alive(pid) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:        # exists, owned by someone else
        return True
    return True


def _leftovers(parent: Path, name: str) -> list:
    """Temporary directories of earlier runs for ``name`` that are abandoned."""
    pattern = re.compile(rf"\.{re.escape(name)}-(old-)?[a-z0-9_]{{8}}")
    out = []
    for entry in parent.iterdir():
        if not pattern.fullmatch(entry.name) or entry.is_symlink() or not entry.is_dir():
            continue
        marker = _read_marker(entry)
        try:
            age = time.time() - entry.stat().st_mtime
        except OSError:
            continue
        if marker is None:
            if age > 60 and not any(entry.iterdir()):   # killed before writing its marker
                out.append((entry, None))
            continue
        here = marker.get("host") == socket.gethostname()
        if (here and not _pid_alive(marker.get("pid"))) or age > _STALE_SECONDS:
            out.append((entry, marker))
    return out


def _clean_leftovers(parent: Path, name: str) -> None:
    for entry, marker in _leftovers(parent, name):
        _remove_report(entry, marker)


def _prepare_out(out, files) -> tuple:
    """Check ``out``, clean leftovers, and make the marked temporary directory.

    Returns (absolute out, temporary directory)."""
    shown = os.fspath(out)
    if not shown:
        raise ParameterError("--out", shown, "must name a directory, e.g. hisride-report")
    target = Path(os.path.realpath(shown))   # a symlinked DIR: its target is replaced
    parent = target.parent
    if target == parent:
        raise ParameterError("--out", shown, "must name a directory other than the root")
    if target.exists() and not target.is_dir():
        raise ParameterError("--out", shown, "exists and is not a directory")
    if not parent.is_dir():
        raise ParameterError("--out", shown, f"parent directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError("--out", shown, f"parent directory {parent} is not writable")
    if target.is_dir():
        _check_replaceable(target, shown)
    _clean_leftovers(parent, target.name)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}-", dir=parent))
    try:
        _write_marker(tmp, files)
    except BaseException:
        tmp.rmdir()
        raise
    return target, tmp


_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap the directory entries ``a`` and ``b`` (Linux renameat2
    with RENAME_EXCHANGE); False where the system or file system cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):      # glibc < 2.28, other libcs
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint]
    renameat2.restype = ctypes.c_int
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP):
        return False                        # the file system cannot exchange
    raise OSError(err, os.strerror(err), str(b))


def _publish(tmp: Path, out: Path, shown: str) -> None:
    """Make the complete report ``tmp`` the directory ``out`` (see the notes above)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp made it private
    if not out.is_dir():
        os.rename(tmp, out)
        return
    _check_replaceable(out, shown)   # again: nothing foreign arrived meanwhile
    previous = _read_marker(out)
    if _exchange(tmp, out):
        old = tmp                    # the previous report (or empty directory) is now here
    elif previous is None:           # an empty directory: one atomic rename replaces it
        os.replace(tmp, out)
        return
    else:
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}-old-", dir=out.parent))
        os.replace(out, old)         # onto the empty directory just made
        try:
            os.replace(tmp, out)
        except BaseException:
            os.replace(old, out)     # put the previous report back
            raise
    if not _remove_report(old, previous):
        warnings.warn(f"the previous report in {shown} held files hisride did not write "
                      f"(added while the report ran); they are kept in {old}", stacklevel=2)


def _discard(tmp: Path, files) -> None:
    """Remove a temporary directory after a failure or an interrupt (only the
    files its marker or the plan names)."""
    if tmp.is_dir():
        marker = _read_marker(tmp) or {"files": list(files)}
        _remove_report(tmp, marker)



# Public names (the underscored ones stay for the tests that patch them).
prepare_out, publish, discard, write_marker = _prepare_out, _publish, _discard, _write_marker
