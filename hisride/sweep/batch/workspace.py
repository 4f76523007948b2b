"""The hot path's arithmetic: reused workspace buffers and the lazy 2x2 algebra.

A chunk's (nodes x rows) temporaries live in the buffers of a :class:`_Work`
(numpy temporaries of this size would be mmapped and page-faulted on every
operation); the lazy algebra (``_mul``, ``_add``, ...) skips the Python
scalars 0 and 1 and computes everything else into those buffers.
"""

from __future__ import annotations

import threading

import numpy as np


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
