"""Figures of the nonlinear analyses (:mod:`hisride.nonlinear`): each takes
results and returns ``(fig, axes)``; :func:`hisride.plots.save` writes them."""

from __future__ import annotations

import numpy as np

from .plots import _pyplot

__all__ = ["plot_record", "plot_validity_map"]

_TRACES = (("bounce_acc", "bounce acc. [m/s^2]"), ("roll_acc", "roll acc. [rad/s^2]"),
           ("tyre_force_left", "tyre force left [N]"), ("deflection_left", "deflection left [m]"))


def plot_record(record, other=None, span_s: float = 5.0):
    """Time traces (the first ``span_s`` seconds) and periodogram PSDs of a
    :class:`~hisride.nonlinear.RideRecord`, with ``other`` (the same road by
    another model) overlaid.

    Parameters
    ----------
    record : RideRecord
    other : RideRecord, optional
    span_s : float
        Length of the time traces [s].
    """
    plt = _pyplot()
    fig, axes = plt.subplots(len(_TRACES), 2, figsize=(11, 9), constrained_layout=True)
    recs = [record] + ([other] if other is not None else [])
    styles = [dict(color="C3", lw=0.9), dict(color="C0", lw=0.9, ls="--")]
    for rec, st in zip(recs, styles):
        show = rec.t <= span_s
        f, psd = rec.psd()
        # a smoother PSD for the eye: mean over bands of 8 bins
        m = max(1, min(8, f.size // 64))
        nb = (f.size - 1) // m
        fb = f[1:1 + nb * m].reshape(nb, m).mean(axis=1)
        for row, (key, label) in enumerate(_TRACES):
            axes[row, 0].plot(rec.t[show], rec.outputs[key][show], label=rec.model, **st)
            pb = psd[key][1:1 + nb * m].reshape(nb, m).mean(axis=1)
            axes[row, 1].loglog(fb, pb, label=rec.model, **st)
            axes[row, 0].set_ylabel(label)
            axes[row, 1].set_ylabel("PSD [unit^2/Hz]")
    lo, hi = record.band_hz
    for row in range(len(_TRACES)):
        axes[row, 1].set_xlim(max(lo, 0.2), 2 * hi)
        axes[row, 1].axvline(hi, color="0.6", lw=0.6)
        for ax in axes[row]:
            ax.grid(True, alpha=0.3, which="both")
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("frequency [Hz]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{record.duration:g} s record at {record.speed:g} m/s: time traces and "
                 f"response PSDs", fontsize=10)
    return fig, axes


def plot_validity_map(vmap):
    """Heat maps of the same-road relative error (percent) of the linear and
    the equivalent-linear model against the nonlinear one: rows road classes,
    columns speeds, one pair of panels per output; failed cells hatched."""
    plt = _pyplot()
    keys = vmap.keys
    fig, axes = plt.subplots(2, len(keys), figsize=(3.2 * len(keys) + 1, 6.4),
                             constrained_layout=True, squeeze=False)
    limit = 50.0
    im = None
    for row, model in enumerate(("linear", "equivalent")):
        for col, key in enumerate(keys):
            ax = axes[row, col]
            err = 100 * vmap.error(model, key)
            im = ax.imshow(np.clip(err, -limit, limit), cmap="RdBu_r", vmin=-limit,
                           vmax=limit, aspect="auto", origin="upper")
            for i in range(err.shape[0]):
                for j in range(err.shape[1]):
                    txt = "failed" if not np.isfinite(err[i, j]) else f"{err[i, j]:+.0f}"
                    bold = np.isfinite(err[i, j]) and abs(err[i, j]) <= 100 * vmap.tolerance
                    dark = np.isfinite(err[i, j]) and abs(err[i, j]) > 0.6 * limit
                    ax.text(j, i, txt, ha="center", va="center", fontsize=8,
                            color="white" if dark else "black",
                            fontweight="bold" if bold else "normal")
            ax.set_xticks(range(len(vmap.speeds)), [f"{s:g}" for s in vmap.speeds])
            ax.set_yticks(range(len(vmap.classes)), list(vmap.classes))
            ax.set_title(f"{'linear' if model == 'linear' else 'equivalent-linear'}: {key}",
                         fontsize=9)
            if col == 0:
                ax.set_ylabel("ISO 8608 class")
            if row == 1:
                ax.set_xlabel("speed [m/s]")
    fig.colorbar(im, ax=axes, shrink=0.8, label="RMS error vs nonlinear [%] (bold: within "
                                                 f"{100 * vmap.tolerance:g} %)")
    fig.suptitle(f"{vmap.car_name}: validity of the linear models ({len(vmap.seeds)} seeds x "
                 f"{vmap.duration:g} s per cell)", fontsize=10)
    return fig, axes
