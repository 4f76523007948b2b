"""Figures.  Every function takes results, returns ``(fig, axes)`` and never
calls ``show()``; :func:`save` writes a figure and closes it.

Frequencies are shown in Hz; the data stay SI.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .mechanics import DOFS

__all__ = ["plot_displacement_frf", "save", "VEHICLE_STYLE"]

#: Line styles of the three vehicles of the study.
VEHICLE_STYLE = {
    "his": dict(color="C3", lw=2.0, label="HIS"),
    "equivalent_bounce": dict(color="C0", lw=1.4, ls="--", label="equivalent bounce"),
    "equivalent_roll": dict(color="C2", lw=1.4, ls="-.", label="equivalent roll"),
}

_DOF_TITLES = {"y_wl": "left wheel  |y_wl / xi| [m/m]",
               "y_wr": "right wheel  |y_wr / xi| [m/m]",
               "y": "body bounce  |y / xi| [m/m]",
               "theta": "body roll  |theta / xi| [rad/m]"}


def _pyplot():
    import matplotlib
    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg")
        except Exception:  # pragma: no cover - a GUI backend already in use
            pass
    import matplotlib.pyplot as plt
    return plt


def style(name: str) -> dict:
    """Line style for a vehicle name (a neutral default for other names)."""
    return dict(VEHICLE_STYLE.get(name, dict(label=name)))


def plot_displacement_frf(freqs_hz, frfs: dict, road_input: str = "left"):
    """Figure 2 of the seed paper: |T| of the four DOFs for one road input.

    Parameters
    ----------
    freqs_hz : array_like, shape (n,)
        Frequencies [Hz].
    frfs : dict
        {vehicle name: displacement FRFs, shape (n, 4, 2)} as from
        :func:`hisride.frf`.
    road_input : {"left", "right"}
        Which road input the curves respond to.

    Returns
    -------
    fig, axes : matplotlib Figure and a (2, 2) array of Axes
        Axes of the same quantity share their scales across vehicles.
    """
    plt = _pyplot()
    col = 0 if road_input == "left" else 1
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True, constrained_layout=True)
    f = np.asarray(freqs_hz)
    for ax, (i, dof) in zip(axes.flat, enumerate(DOFS)):
        for name, t in frfs.items():
            ax.plot(f, np.abs(t[:, i, col]), **style(name))
        ax.set_title(_DOF_TITLES[dof], fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.set_xlim(f.min(), f.max())
        ax.set_ylim(bottom=0)
    for ax in axes[1]:
        ax.set_xlabel("frequency [Hz]")
    axes[0, 0].legend()
    fig.suptitle(f"Displacement FRFs for a {road_input} road input")
    return fig, axes


def save(fig, path) -> Path:
    """Write ``fig`` to ``path`` (PNG, 120 dpi) and close it; returns the path."""
    plt = _pyplot()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
