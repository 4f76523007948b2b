"""Figures.  Every function takes results, returns ``(fig, axes)`` and never
calls ``show()``; :func:`save` writes a figure and closes it.

Frequencies are shown in Hz; the data stay SI.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .mechanics import DOFS

__all__ = ["plot_displacement_frf", "save", "VEHICLE_STYLE", "plot_stiffness_bars",
           "plot_dynamic_stiffness", "plot_corner_frf", "plot_mode_shapes", "plot_root_map",
           "plot_wheelbase_filtering"]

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
    # The user's backend is left alone (the CLI and the examples choose Agg);
    # importing pyplot lazily keeps ``import hisride`` free of it.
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


#: Default input/output pairs of :func:`plot_bode_overlay`.
BODE_PAIRS = (("xi_l", "y_wl"), ("xi_l", "y_wr"), ("xi_l", "y"), ("xi_l", "theta"))


def _siso(sys, inp: str, out: str):
    import control
    from .errors import ParameterError
    try:
        i, o = sys.input_labels.index(inp), sys.output_labels.index(out)
    except ValueError:
        raise ParameterError("pair", (inp, out), f"must name an input of {sys.input_labels} "
                             f"and an output of {sys.output_labels}") from None
    return control.ss(sys.A, np.asarray(sys.B)[:, [i]], np.asarray(sys.C)[[o]],
                      np.asarray(sys.D)[[o]][:, [i]], name=f"{sys.name}: {inp}->{out}")


def plot_bode_overlay(freqs_hz, systems: dict, exact: dict, pairs=BODE_PAIRS,
                      inputs=("xi_l", "xi_r")):
    """Bode overlay of the LTI models and the exact FRFs (``control.bode_plot``).

    Parameters
    ----------
    freqs_hz : array_like
        Frequencies [Hz] of the exact FRFs (> 0).
    systems : dict
        {vehicle name: LTI system from :func:`hisride.lti`}.
    exact : dict
        {vehicle name: :func:`hisride.vehicle.named_frf` of the exact model}.
    pairs : sequence of (input, output)
        Road input (one of ``inputs``) and an output that does not depend on
        the road velocity (not the tyre forces).
    inputs : sequence of str
        The road-height inputs in the column order of the exact FRFs
        (a full car: ``xi_<corner>`` in corner order).

    Returns
    -------
    fig, axes : Figure and (2, len(pairs)) array of Axes (magnitude, phase)
    """
    import control
    plt = _pyplot()
    f = np.asarray(freqs_hz, dtype=float)
    omega = 2 * np.pi * f
    fig, axes = plt.subplots(2, len(pairs), figsize=(4.2 * len(pairs), 6.5), sharex=True,
                             squeeze=False, constrained_layout=True)
    for k, (inp, out) in enumerate(pairs):
        col = list(inputs).index(inp) if inp in inputs else None
        if col is None:
            from .errors import ParameterError
            raise ParameterError("pair input", inp, f"must be one of {', '.join(inputs)}")
        data, labels = [], []
        for name, sys in systems.items():
            st = style(name)
            data.append(_siso(sys, inp, out))
            labels.append(f"{st['label']} LTI ({sys.nstates} states)")
            data.append(control.frd(exact[name][out][:, col], omega))
            labels.append(f"{st['label']} exact")
        control.bode_plot(data, omega, ax=axes[:, [k]], label=labels, Hz=True, dB=False,
                          title=f"{out} / {inp}", legend_loc=False)
        # exact: thick faint line below; LTI: thin dashed on top
        for ax in axes[:, k]:
            lines = ax.get_lines()
            for j, line in enumerate(lines[:len(data)]):
                name = list(systems)[j // 2]
                line.set_color(style(name).get("color", "k"))
                if j % 2:
                    line.set(lw=4, alpha=0.35, ls="-", zorder=1)
                else:
                    line.set(lw=1.2, ls="--", zorder=3)
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Exact impedance model (thick) vs rational LTI model (dashed)")
    return fig, axes


def plot_pole_map(systems: dict, modes: dict | None = None, fmax_hz: float = 30.0):
    """Pole map of LTI models, zoomed to the poles with |s| <= 1.5 * 2 pi fmax_hz.

    Parameters
    ----------
    systems : dict
        {vehicle name: LTI system}.
    modes : dict, optional
        {vehicle name: :class:`hisride.Modes`} whose structural poles are
        marked and labelled.
    fmax_hz : float
        Upper limit of the imaginary axis [Hz].

    Returns
    -------
    fig, ax
    """
    import control
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5.5), constrained_layout=True)
    wmax = 2 * np.pi * fmax_hz
    shown = []
    for name, sys in systems.items():
        p = control.poles(sys)
        p = p[np.abs(p) <= 1.5 * wmax]
        shown.append(p)
        st = style(name)
        ax.plot(p.real, p.imag / (2 * np.pi), "x", color=st.get("color"), label=st["label"],
                ms=7, mew=1.5)
    for name, m in (modes or {}).items():
        for mode in m:
            ax.annotate(f"{mode.label}", (mode.pole.real, mode.pole.imag / (2 * np.pi)),
                        fontsize=7, xytext=(4, 4), textcoords="offset points",
                        color=style(name).get("color"))
    allp = np.concatenate(shown) if shown else np.array([-1.0 + 1j])
    ax.set_xlim(1.15 * min(allp.real.min(), -1.0), 0.05 * abs(allp.real.min()) + 0.5)
    top = min(fmax_hz, 1.25 * max(np.abs(allp.imag).max() / (2 * np.pi), 1.0))
    ax.set_ylim(-top, top)
    _s_plane(ax, "Poles of the LTI models")
    return fig, ax


def _s_plane(ax, title: str) -> None:
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("Re s [1/s]")
    ax.set_ylabel("Im s / 2 pi [Hz]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(title)


def plot_root_map(all_modes: dict, fmax_hz: float = 30.0):
    """Exact roots of several cars in the s-plane, structural modes labelled.

    Parameters
    ----------
    all_modes : dict
        {car name: Modes or CarModes} (:func:`hisride.exact_modes`); the
        other roots below 1.5 ``fmax_hz`` are marked too.
    fmax_hz : float

    Returns
    -------
    fig, ax
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5.5), constrained_layout=True)
    for name, modes in all_modes.items():
        st = style(name)
        p = np.array([m.pole for m in modes] + [m.pole for m in modes.extra
                                                  if abs(m.pole) <= 2 * np.pi * 1.5 * fmax_hz])
        ax.plot(p.real, p.imag / (2 * np.pi), "x", color=st.get("color"), label=st["label"],
                ms=7, mew=1.5)
        for m in modes:
            ax.annotate(m.label, (m.pole.real, m.pole.imag / (2 * np.pi)), fontsize=7,
                        xytext=(4, 4), textcoords="offset points", color=st.get("color"))
    _s_plane(ax, "Exact roots of det D(s)")
    return fig, ax


#: Panels of :func:`plot_response_psd` (the seed paper's Figures 3 and 4).
PSD_PANELS = (("bounce_acc_wk", "weighted bounce acc. (Wk) [(m/s^2)^2/Hz]"),
              ("roll_acc_we", "weighted roll acc. (We) [(rad/s^2)^2/Hz]"),
              ("tyre_force_left", "dynamic tyre force, left [N^2/Hz]"),
              ("deflection_left", "suspension deflection, left [m^2/Hz]"))


def plot_response_psd(freqs_hz, psds: dict, speed: float, panels=PSD_PANELS):
    """Figures 3/4 of the seed paper: response PSDs of the three vehicles.

    Parameters
    ----------
    freqs_hz : array_like
        Frequencies [Hz].
    psds : dict
        {vehicle name: {signal: one-sided PSD array}} as from
        :func:`hisride.ride.response_psd`.
    speed : float
        Vehicle speed [m/s], for the title.
    panels : sequence of (signal, title)

    Returns
    -------
    fig, axes : Figure and (2, 2) array of Axes
    """
    plt = _pyplot()
    f = np.asarray(freqs_hz)
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True, constrained_layout=True)
    for ax, (key, title) in zip(axes.flat, panels):
        for name, psd in psds.items():
            ax.plot(f, psd[key], **style(name))
        ax.set_title(title, fontsize=10)
        ax.set_xlim(f.min(), f.max())
        ax.set_ylim(bottom=0)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("frequency [Hz]")
    axes[0, 0].legend()
    fig.suptitle(f"Response PSDs at {speed:g} m/s")
    return fig, axes


def plot_rms_bars(values: dict, speeds, keys=("bounce_acc_wk", "roll_acc_we",
                                               "tyre_force_left", "deflection_left")):
    """Bar chart of RMS ride indices relative to the HIS car (HIS = 1).

    Parameters
    ----------
    values : dict
        {vehicle: {speed: {signal: RMS}}} as in :class:`hisride.ride.RideRMS`.
    speeds : sequence of float
        [m/s], one panel each.
    keys : sequence of str
        Signals to show.

    Returns
    -------
    fig, axes : Figure and array of Axes (one per speed)
    """
    plt = _pyplot()
    speeds = list(speeds)
    fig, axes = plt.subplots(1, len(speeds), figsize=(5.5 * len(speeds), 4.2), squeeze=False,
                             constrained_layout=True, sharey=True)
    names = list(values)
    width = 0.8 / len(names)
    x = np.arange(len(keys))
    for ax, s in zip(axes[0], speeds):
        ref = values.get("his", values[names[0]])[s]
        for j, n in enumerate(names):
            rel = [values[n][s][k] / ref[k] for k in keys]
            st = style(n)
            ax.bar(x + (j - (len(names) - 1) / 2) * width, rel, width, label=st["label"],
                   color=st.get("color"))
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_xticks(x, [k.replace("_", " ") for k in keys], rotation=15)
        ax.set_title(f"{s:g} m/s")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].set_ylabel("RMS / RMS of the HIS car")
    axes[0, 0].legend()
    return fig, axes[0]


# --- full cars (any corners) ------------------------------------------------------

VEHICLE_STYLE.update({
    "car": dict(color="C3", lw=2.0, label="car"),
    "equivalent_realistic": dict(color="C1", lw=1.4, ls=":", label="equivalent realistic"),
})

_STIFFNESS_TITLES = {"bounce": "bounce [N/m]", "pitch": "pitch [N m/rad]",
                     "roll": "roll [N m/rad]", "warp": "warp [N/m]"}


def plot_stiffness_bars(tables: dict):
    """The stiffness table as bars: one panel per entry, one bar per car.

    Parameters
    ----------
    tables : dict
        {car name: :func:`hisride.stiffness` table}.

    Returns
    -------
    fig, axes : Figure and a 1-D array of Axes, one per entry
    """
    plt = _pyplot()
    keys = [k for k in _STIFFNESS_TITLES if all(k in t for t in tables.values())]
    fig, axes = plt.subplots(1, len(keys), figsize=(3.2 * len(keys), 3.6),
                             constrained_layout=True, squeeze=False)
    names = list(tables)
    for ax, key in zip(axes[0], keys):
        vals = [tables[n][key] for n in names]
        ax.bar(range(len(names)), vals,
               color=[style(n).get("color", "C7") for n in names])
        ax.set_xticks(range(len(names)), [style(n)["label"] for n in names], rotation=30,
                      ha="right", fontsize=8)
        ax.set_title(_STIFFNESS_TITLES[key], fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle("Static stiffness (body free to settle, wheels on their tyres)")
    return fig, axes[0]


def plot_dynamic_stiffness(freqs_hz, tables: dict):
    """|k(j omega)| of each stiffness entry against frequency, one line per car.

    Parameters
    ----------
    freqs_hz : array_like, shape (n,)
    tables : dict
        {car name: :func:`hisride.car.stiffness.dynamic_stiffness_table`}.

    Returns
    -------
    fig, axes
    """
    plt = _pyplot()
    keys = [k for k in _STIFFNESS_TITLES if all(k in t for t in tables.values())]
    fig, axes = plt.subplots(1, len(keys), figsize=(3.4 * len(keys), 3.4), sharex=True,
                             constrained_layout=True, squeeze=False)
    f = np.asarray(freqs_hz)
    for ax, key in zip(axes[0], keys):
        for name, t in tables.items():
            ax.semilogy(f, t[key], **style(name))
        ax.set_title("|" + _STIFFNESS_TITLES[key].replace(" [", "| ["), fontsize=10)
        ax.set_xlabel("frequency [Hz]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Dynamic stiffness")
    return fig, axes[0]


def plot_corner_frf(freqs_hz, frfs: dict, car, dofs=None):
    """|T| of chosen DOFs for each input corner (one column per corner).

    Parameters
    ----------
    freqs_hz : array_like, shape (n,)
    frfs : dict
        {name: FRFs (n, n_dofs, n_corners)} as from :func:`hisride.car.model.frf`.
    car : Car
        Names the DOFs and corners.
    dofs : sequence of str, optional
        Rows (default the body DOFs and the input corner's own wheel).

    Returns
    -------
    fig, axes : Figure and a (n_rows, n_corners) array of Axes
    """
    plt = _pyplot()
    body = list(car.body_dofs)
    rows = list(dofs) if dofs is not None else ["wheel"] + body
    nc = len(car.corners)
    fig, axes = plt.subplots(len(rows), nc, figsize=(3.0 * nc, 2.3 * len(rows)), sharex=True,
                             constrained_layout=True, squeeze=False)
    f = np.asarray(freqs_hz)
    for j, corner in enumerate(car.corner_names):
        for r, dof in enumerate(rows):
            name = f"z_{corner}" if dof == "wheel" else dof
            i = car.dofs.index(name)
            ax = axes[r, j]
            for vname, t in frfs.items():
                ax.plot(f, np.abs(t[:, i, j]), **style(vname))
            unit = "rad/m" if name in ("theta", "phi") else "m/m"
            ax.set_title(f"{name} / xi_{corner} [{unit}]", fontsize=9)
            ax.grid(True, alpha=0.3)
            ax.set_ylim(bottom=0)
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Displacement FRFs per input corner")
    return fig, axes


def plot_mode_shapes(car, modes, scale: float = 0.25):
    """Mode shapes drawn as the car's corners moving (oblique plan view).

    Each panel shows the body outline through the body points above the
    corners (z + y theta - x phi) and the wheels (dots below), displaced by the
    real part of the normalised mode shape times ``scale`` (in metres of
    drawing per unit shape), over the car at rest (grey).

    Parameters
    ----------
    car : Car
    modes : CarModes or Modes
        From :func:`hisride.exact_modes`.
    scale : float

    Returns
    -------
    fig, axes
    """
    from .car.mechanics import geometry
    plt = _pyplot()
    modes = list(modes)
    ncol = min(4, len(modes))
    nrow = int(np.ceil(len(modes) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 2.8 * nrow),
                             constrained_layout=True, squeeze=False)
    x = np.array([c.x for c in car.corners])
    y = np.array([c.y for c in car.corners])
    n = x.size
    order = np.argsort(np.arctan2(y - y.mean(), x - x.mean()))   # outline around the body
    sx, sy = x + 0.45 * y, 0.45 * y                              # oblique projection
    g = geometry(car)
    for ax, mode in zip(axes.flat, modes):
        shape = np.real(np.asarray(mode.shape))
        zb = g @ shape[n:] * scale
        zw = shape[:n] * scale
        ring = np.r_[order, order[:1]]
        ax.plot(sx[ring], sy[ring], color="0.75", lw=1)
        ax.plot(sx[ring], sy[ring] + zb[ring], color="C3", lw=2)
        ax.plot(sx, sy - 0.35 + zw, "o", color="C0", ms=5)
        for k in range(n):
            ax.plot([sx[k], sx[k]], [sy[k] - 0.35 + zw[k], sy[k] + zb[k]], color="C0", lw=0.8)
        ax.set_title(f"{mode.label}: {mode.f_hz:.2f} Hz, zeta {mode.zeta:.2f}", fontsize=9)
        ax.set_aspect("equal")
        ax.axis("off")
    for ax in list(axes.flat)[len(modes):]:
        ax.axis("off")
    fig.suptitle(f"Mode shapes of {car.name} (body red, wheels blue; front to the right)")
    return fig, axes


def plot_wheelbase_filtering(speeds, rms: dict, marks: dict | None = None,
                             keys=(("bounce_acc_wk", "weighted heave acc. (Wk) [m/s^2]"),
                                   ("pitch_acc_we", "weighted pitch acc. (We) [rad/s^2]"))):
    """RMS against speed, one panel per key, with the wheelbase-filtering speeds.

    Parameters
    ----------
    speeds : array_like
        [m/s]
    rms : dict
        {car: {key: array over speeds}} (:func:`hisride.car.ride.rms_against_speed`).
    marks : dict, optional
        {"bounce": [speeds], "pitch": [speeds]} where the front and rear inputs
        cancel at that body mode (:func:`hisride.car.ride.filtering_speeds`),
        drawn as vertical lines on the matching panel.

    Returns
    -------
    fig, axes
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(keys), figsize=(5.5 * len(keys), 4.2),
                             constrained_layout=True, squeeze=False)
    v = np.asarray(speeds, dtype=float)
    for ax, (key, title) in zip(axes[0], keys):
        for name, per in rms.items():
            ax.plot(v, per[key], **style(name))
        mode = "bounce" if key.startswith("bounce") else "pitch"
        for k, x in enumerate((marks or {}).get(mode, [])):
            ax.axvline(x, color="0.5", lw=0.8, ls=":",
                       label=f"{mode} input cancels" if k == 0 else None)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("speed [m/s]")
        ax.grid(True, alpha=0.3)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=7)
    fig.suptitle("Wheelbase filtering: RMS against speed")
    return fig, axes[0]
