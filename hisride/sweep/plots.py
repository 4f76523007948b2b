"""Pictures of a sweep's table: the Pareto front, one-parameter sensitivity
strips and parallel coordinates of the best designs.

Each takes the table as columns ``{name: ndarray}`` (e.g.
:func:`read_columns` of ``results.parquet``) and returns ``(fig, axes)``;
failed rows (a non-null ``error``) are left out.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..plots import _pyplot

__all__ = ["read_columns", "pareto_front", "plot_pareto", "plot_sensitivity",
           "plot_parallel"]


def read_columns(path) -> dict:
    """{column: ndarray} of a Parquet table (``results.parquet``, ``pareto.parquet``)."""
    import pyarrow.parquet as pq
    table = pq.read_table(path)
    return {name: table.column(name).to_numpy(zero_copy_only=False)
            for name in table.column_names}


def _ok(columns: dict) -> np.ndarray:
    n = len(next(iter(columns.values())))
    err = columns.get("error")
    return np.ones(n, bool) if err is None else np.array([e is None for e in err])


def _column(columns: dict, name: str) -> np.ndarray:
    if name not in columns:
        raise ParameterError("column", name, f"must be one of {', '.join(columns)}")
    return np.asarray(columns[name], dtype=float)


def pareto_front(x, y, maximize_y: bool = False) -> np.ndarray:
    """Indices of the non-dominated points minimising x and minimising (or,
    with ``maximize_y``, maximising) y, sorted by x."""
    from ..handling.tradeoff import pareto_mask
    x, y = np.asarray(x, float), np.asarray(y, float)
    mask = pareto_mask(x, -y if maximize_y else y)
    idx = np.flatnonzero(mask)
    return idx[np.argsort(x[idx], kind="stable")]


def plot_pareto(columns: dict, x: str, y: str, color: str | None = None,
                maximize_y: bool = True, max_points: int = 20000,
                rng: np.random.Generator | None = None):
    """Every design on (``x``, ``y``), coloured by ``color``, the Pareto front
    (minimise x, maximise y by default: comfort against roll stiffness) drawn.

    ``max_points`` designs at most are scattered (a seeded subsample, ``rng``
    default ``numpy.random.default_rng(0)``); the front uses every design.
    """
    plt = _pyplot()
    ok = _ok(columns)
    xv, yv = _column(columns, x)[ok], _column(columns, y)[ok]
    if not xv.size:
        raise ParameterError("columns", "<table>", "has no successful design to draw")
    fig, ax = plt.subplots(figsize=(7.5, 5), constrained_layout=True)
    show = np.arange(xv.size)
    if xv.size > max_points:
        show = (rng or np.random.default_rng(0)).choice(xv.size, max_points, replace=False)
    kw = {}
    if color is not None:
        kw = dict(c=_column(columns, color)[ok][show], cmap="viridis")
    sc = ax.scatter(xv[show], yv[show], s=6, alpha=0.6, **kw)
    if color is not None:
        fig.colorbar(sc, ax=ax, label=color)
    front = pareto_front(xv, yv, maximize_y)
    ax.step(xv[front], yv[front], where="post", color="C3",
            lw=2, label=f"Pareto front ({front.size} designs)")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig, ax


def plot_sensitivity(columns: dict, parameters, output: str, bins: int = 20):
    """One strip per parameter: ``output`` against it (binned median and the
    10-90 % band over the other parameters' spread)."""
    plt = _pyplot()
    params = list(parameters)
    if not params:
        raise ParameterError("parameters", params, "must name at least one parameter column")
    ok = _ok(columns)
    yv = _column(columns, output)[ok]
    fig, axes = plt.subplots(1, len(params), figsize=(3.2 * len(params), 3.2), sharey=True,
                             constrained_layout=True, squeeze=False)
    for ax, name in zip(axes[0], params):
        xv = _column(columns, name)[ok]
        log = xv.min() > 0 and xv.max() / xv.min() > 20
        edges = (np.geomspace if log else np.linspace)(xv.min(), xv.max(), bins + 1)
        which = np.clip(np.searchsorted(edges, xv, side="right") - 1, 0, bins - 1)
        mids, med, lo, hi = [], [], [], []
        for k in range(bins):
            sel = yv[which == k]
            if sel.size:
                mids.append(np.sqrt(edges[k] * edges[k + 1]) if log else
                            0.5 * (edges[k] + edges[k + 1]))
                q = np.quantile(sel, [0.1, 0.5, 0.9])
                lo.append(q[0])
                med.append(q[1])
                hi.append(q[2])
        ax.fill_between(mids, lo, hi, alpha=0.3, color="C0")
        ax.plot(mids, med, color="C0")
        if log:
            ax.set_xscale("log")
        ax.set_xlabel(name)
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel(output)
    return fig, axes


def plot_parallel(columns: dict, names, by: str, best: int = 50):
    """Parallel coordinates of the ``best`` designs by ``by`` (smallest first),
    each axis ``names`` scaled to [0, 1] over the successful designs."""
    plt = _pyplot()
    names = list(names)
    ok = _ok(columns)
    key = _column(columns, by)[ok]
    order = np.argsort(key, kind="stable")[:best]
    fig, ax = plt.subplots(figsize=(1.6 * len(names) + 2, 4.5), constrained_layout=True)
    data = []
    for name in names:
        v = _column(columns, name)[ok]
        span = v.max() - v.min()
        data.append((v - v.min()) / span if span > 0 else np.zeros_like(v))
    data = np.array(data)[:, order]
    colors = plt.get_cmap("viridis")(np.linspace(0, 1, max(order.size, 1)))
    for j in range(order.size)[::-1]:
        ax.plot(range(len(names)), data[:, j], color=colors[j], alpha=0.7, lw=1)
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(names, rotation=20, ha="right")
    ax.set_ylabel("scaled to [0, 1] over the sweep")
    ax.set_title(f"the {order.size} designs with the lowest {by} (dark: best)")
    ax.grid(True, axis="x", alpha=0.5)
    return fig, ax
