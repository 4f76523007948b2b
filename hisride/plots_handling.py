"""Figures of the handling analyses (:mod:`hisride.handling`): each takes
results and returns ``(fig, axes)``; :func:`hisride.plots.save` writes them."""

from __future__ import annotations

import numpy as np

from .plots import _pyplot, style

__all__ = ["plot_roll_frf", "plot_roll_responses", "plot_step_steer", "plot_split_study"]


def plot_roll_frf(freqs_hz, frfs: dict):
    """|theta / a_y| [deg/g] and its phase [deg] against frequency [Hz].

    Parameters
    ----------
    freqs_hz : array_like (n,)
    frfs : dict
        {car name: complex theta / a_y [deg/g], shape (n,)}
        (:func:`hisride.handling.roll_frf`).
    """
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    f = np.asarray(freqs_hz)
    for name, h in frfs.items():
        axes[0].plot(f, np.abs(h), **style(name))
        axes[1].plot(f, np.degrees(np.unwrap(np.angle(h))), **style(name))
    axes[0].set_ylabel("|theta / a_y| [deg/g]")
    axes[1].set_ylabel("phase [deg]")
    axes[1].set_xlabel("frequency [Hz]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].set_ylim(bottom=0)
    axes[0].legend()
    fig.suptitle("Roll response to lateral acceleration (exact model)")
    return fig, axes


def plot_roll_responses(responses: dict):
    """Roll angle under a step and a ramp of a_y.

    Parameters
    ----------
    responses : dict
        {car name: (step, ramp)} :class:`hisride.handling.RollResponse` pairs.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True, constrained_layout=True)
    for name, pair in responses.items():
        for ax, r in zip(axes, pair):
            ax.plot(r.time_s, r.theta_deg, **style(name))
            ax.axhline(r.steady_deg, color="0.6", lw=0.8, ls=":")
    for ax, r in zip(axes, next(iter(responses.values()))):
        what = "step" if r.kind == "step" else f"{r.time_s[np.argmax(r.ay_g >= r.ay_g[-1])]:g} s ramp"
        ax.set_title(f"{what} of a_y to {r.ay_g[-1]:g} g", fontsize=10)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("roll angle theta [deg]")
    axes[0].legend()
    return fig, axes


def plot_step_steer(responses: dict):
    """Yaw rate and roll angle after a step steer.

    Parameters
    ----------
    responses : dict
        {car name: :class:`hisride.handling.SteerResponse`}.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for name, r in responses.items():
        axes[0].plot(r.time_s, r.yaw_rate_deg_s, **style(name))
        axes[1].plot(r.time_s, r.roll_out_deg, **style(name))
    r = next(iter(responses.values()))
    axes[0].set_ylabel("yaw rate r [deg/s]")
    axes[1].set_ylabel("roll angle theta [deg]")
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    fig.suptitle(f"Step steer at {r.speed:g} m/s to {r.ay_g:g} g (linear yaw-roll model)")
    return fig, axes


def plot_split_study(studies: dict, points: dict | None = None):
    """Understeer gradient against the front share of the lateral load transfer.

    Parameters
    ----------
    studies : dict
        {car name: :class:`hisride.handling.yaw.SplitStudy`}, drawn as lines.
    points : dict, optional
        {car name: (front share, understeer gradient [deg/g])}, drawn as marks.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for name, s in studies.items():
        st = style(name)
        st["label"] = f"{st.get('label', name)}: bars {s.total_bar_rate:.0f} N/m shared"
        ax.plot(s.load_transfer_shares, s.understeer_deg_per_g, marker=".", **st)
    for name, (x, y) in (points or {}).items():
        st = style(name)
        ax.plot([x], [y], "o", color=st.get("color", "k"), ms=7,
                label=f"{st.get('label', name)} as built")
    ax.set_xlabel("front share of the lateral load transfer [-]")
    ax.set_ylabel("understeer gradient [deg/g]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig, ax
