"""The "Handling" section of both reports (half-car and corner-form car).

Half-car (one axle): the static table, the roll FRF to a_y and the roll
step / ramp responses.  Full car (two axles, tyres given): also the step
steer of the yaw-roll model, the understeer gradient against the roll
stiffness split, and the ride-handling trade-off figure.  A car without
``body.cg_height`` gets a paragraph saying what to add, and no figures.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .handling import as_car, handling_table, roll_frf, roll_response, step_steer
from .plots import save

__all__ = ["HandlingSection", "handling_files", "handling_section", "STEER_SPEED", "STEER_AY_G",
           "ROLL_AY_G"]

#: The issue's manoeuvres: a step steer at 25 m/s to 0.4 g, a_y steps and ramps to 0.5 g.
STEER_SPEED, STEER_AY_G, ROLL_AY_G = 25.0, 0.4, 0.5
#: Band of the roll FRF [Hz] (most manoeuvres live there).
ROLL_BAND_HZ = (0.0, 5.0)


def _has_yaw(car) -> bool:
    c = as_car(car)
    return c.has_pitch and len({x.x for x in c.corners}) == 2 and \
        all(x.cornering_stiffness is not None for x in c.corners)


def handling_files(car) -> tuple:
    """The figure files :func:`handling_section` writes for ``car``."""
    c = as_car(car)
    if c.body.cg_height is None or not c.has_roll:
        return ()
    files = ("roll_frf.png", "roll_step.png")
    if _has_yaw(c):
        files += ("step_steer.png", "understeer_split.png")
        if c.is_his:           # the trade-off compares the HIS family with its conventional one
            files += ("tradeoff.png",)
    return files


def handling_steps(car) -> int:
    """The progress steps :func:`handling_section` reports for ``car``."""
    return {0: 0, 2: 1, 4: 2}.get(len(handling_files(car)), 3)


@dataclass
class HandlingSection:
    """What the section adds: ``results`` (for results.json), ``figures``
    [(path, caption)], and :meth:`write` for the document."""

    results: dict
    figures: list = field(default_factory=list)
    note: str | None = None

    def write(self, doc) -> None:
        doc.h(2, "Handling")
        if self.note:
            doc.p(self.note)
            return
        doc.p("Body-load model (README, Handling): the body rolls about the roll axis through "
              "the axles' roll centres, pitches about the ground line, gravity acts on the "
              "shifted centre of mass; a_y > 0 is a left turn, roll > 0 leans the body out of "
              "it. Load transfer: half the difference of an axle's tyre loads, geometric "
              "(roll centre) and unsprung parts included.")
        table = self.results["static"]
        keys = list(next(iter(table.values())))
        doc.table(["car"] + keys, [[n] + [f"{row[k]:.5g}" for k in keys]
                                   for n, row in table.items()])
        dyn = self.results["roll_response"]
        doc.table(["car", "manoeuvre", "steady roll [deg]", "peak roll [deg]", "overshoot",
                   "peak roll rate [deg/s]"],
                  [[n, kind, f"{r['steady_roll_deg']:.3f}", f"{r['peak_roll_deg']:.3f}",
                    f"{100 * r['roll_overshoot']:.1f} %", f"{r['peak_roll_rate_deg_s']:.2f}"]
                   for n, per in dyn.items() for kind, r in per.items()])
        steer = self.results.get("step_steer")
        if steer:
            doc.p(f"Step steer at {STEER_SPEED:g} m/s to {STEER_AY_G:g} g steady (tyres "
                  "linearised there, load sensitivity included):")
            doc.table(["car", "steer [deg]", "understeer [deg/g]", "yaw rise [s]",
                       "yaw overshoot", "roll [deg]", "yaw gain 1 Hz [1/s]",
                       "gain / steady", "phase lag 1 Hz [deg]"],
                      [[n, f"{r['steer_deg']:.3f}", f"{r['understeer_deg_per_g']:.3f}",
                        f"{r['yaw_rise_s']:.3f}", f"{100 * r['yaw_overshoot']:.1f} %",
                        f"{r['roll_deg']:.3f}", f"{r['yaw_gain_1hz']:.3f}",
                        f"{r['yaw_gain_ratio_1hz']:.3f}", f"{r['yaw_phase_lag_1hz_deg']:.1f}"]
                       for n, r in steer.items()])
        answer = self.results.get("tradeoff_summary")
        if answer:
            doc.p(answer)


def handling_section(cars: dict, tmp: Path, road=None, tradeoff_speed: float = 20.0,
                     progress=None) -> HandlingSection:
    """Compute the section for ``cars`` {fleet name: car} (the subject first)
    and write its figures into ``tmp``."""
    from .plots_handling import (plot_roll_frf, plot_roll_responses, plot_split_study,
                                 plot_step_steer)
    subject = next(iter(cars.values()))
    if not handling_files(subject):
        why = ("the car has no roll DOF" if not as_car(subject).has_roll else
               "the vehicle file gives no body.cg_height (the height of the body's centre of "
               "mass above the ground [m]); add it, and per corner roll_centre_height and "
               "cornering_stiffness, to get the handling section")
        return HandlingSection({"skipped": why}, note=f"No handling analysis: {why}.")
    tmp = Path(tmp)
    static = {n: handling_table(c).as_dict() for n, c in cars.items()}
    f = np.linspace(*ROLL_BAND_HZ, 251)
    figures = []
    fig, _ = plot_roll_frf(f, {n: roll_frf(c, f) for n, c in cars.items()})
    figures.append((save(fig, tmp / "roll_frf.png"),
                    "Roll angle per lateral acceleration, 0-5 Hz (exact model)"))
    responses = {n: (roll_response(c, "step", ROLL_AY_G), roll_response(c, "ramp", ROLL_AY_G))
                 for n, c in cars.items()}
    fig, _ = plot_roll_responses(responses)
    figures.append((save(fig, tmp / "roll_step.png"),
                    f"Roll under a step and a 1 s ramp of a_y to {ROLL_AY_G:g} g (LTI model)"))
    results = {"static": static,
               "roll_response": {n: {"step": s.as_dict(), "ramp": r.as_dict()}
                                 for n, (s, r) in responses.items()}}
    if progress:
        progress("handling: static table, roll FRF and responses")
    if _has_yaw(subject):
        from .handling.yaw import split_study
        steer = {n: step_steer(c, STEER_SPEED, STEER_AY_G) for n, c in cars.items()}
        results["step_steer"] = {n: r.as_dict() for n, r in steer.items()}
        fig, _ = plot_step_steer(steer)
        figures.append((save(fig, tmp / "step_steer.png"),
                        f"Step steer at {STEER_SPEED:g} m/s to {STEER_AY_G:g} g"))
        studies = {}
        for n, c in cars.items():
            if as_car(c).anti_roll_bars and not as_car(c).is_his:
                studies[n] = split_study(c, ay_g=STEER_AY_G)
        his = {n: c for n, c in cars.items() if as_car(c).is_his}
        for n, c in his.items():
            # an HIS car's split changed by a bar pair of a fifth of its roll stiffness
            from .car.loads import axles
            track = axles(as_car(c))[0].track
            rate = 0.2 * sum(static[n][k] for k in ("roll_stiffness_front",
                                                    "roll_stiffness_rear")) / track ** 2
            studies[n] = split_study(c, total_bar_rate=rate, ay_g=STEER_AY_G, keep_bars=True)
        points = {n: (static[n]["front_load_transfer_share"],
                      static[n]["understeer_gradient_deg_per_g"]
                      if "understeer_gradient_deg_per_g" in static[n] else
                      steer[n].understeer_deg_per_g) for n in cars}
        results["split_study"] = {n: s.as_dict() for n, s in studies.items()}
        fig, _ = plot_split_study(studies, points)
        figures.append((save(fig, tmp / "understeer_split.png"),
                        "Understeer gradient against the front share of the lateral load "
                        "transfer: anti-roll bars shared between the axles (lines), the cars "
                        "as built (marks)"))
        if progress:
            progress("handling: step steer and roll-stiffness split")
    if _has_yaw(subject) and as_car(subject).is_his:
        from .handling.tradeoff import tradeoff
        trade = tradeoff(subject, speed=tradeoff_speed, road=road)
        results["tradeoff"] = trade.as_dict()
        fig, _ = trade.plot()
        figures.append((save(fig, tmp / "tradeoff.png"),
                        f"Ride-handling trade-off at {tradeoff_speed:g} m/s: roll gradient "
                        "against weighted heave acceleration and tyre force, Pareto fronts "
                        "of the HIS and conventional families"))
        results["tradeoff_summary"] = _tradeoff_text(trade)
        if progress:
            progress("handling: ride-handling trade-off")
    results["figures"] = [p.name for p, _ in figures]
    return HandlingSection(results, figures)


def _tradeoff_text(trade) -> str:
    """One sentence per ride axis: which family's Pareto front is lower, where."""
    parts = []
    for y, what in (("bounce_acc_wk", "weighted heave acceleration"),
                    ("tyre_force", "tyre force")):
        d = trade.dominates(y)

        def spans(key):
            return ", ".join(f"{a:.2f}-{b:.2f}" for a, b in d[key]) or "nowhere"
        if d["his_dominates"]:
            verdict = "the HIS front dominates the conventional one"
        elif d["conventional_dominates"]:
            verdict = "the conventional front dominates the HIS one"
        else:
            verdict = "neither front dominates"
        parts.append(f"On {what} {verdict} (HIS lower at roll gradients {spans('his_better_deg_per_g')} "
                     f"deg/g, conventional lower at {spans('conventional_better_deg_per_g')} deg/g).")
    return (f"Trade-off at {trade.speed:g} m/s: " + " ".join(parts) +
            " Anti-roll bars resist roll only, so soft springs with stiff bars reach low roll "
            "and low heave together; the HIS knobs (gas volume, valves) move roll but barely "
            "heave.")
