"""Benchmark: exact FRF of the full car ``full_car_roll_his``, 10,000 frequencies,
all four road inputs (issue 10: at most 30 ms on one core), and the full-car
RMS table, 3 cars x 2 speeds, every output (issue 11: by H2 at most 150 ms, by
quadrature at most 500 ms once the models exist).

Baselines, measured in the same run: a loop that builds D(s) and F(s) and calls
numpy.linalg.solve once per frequency; for the RMS table, a fixed-grid Simpson
rule over 200,001 frequencies of the exact PSDs.  Also times the static
stiffness table and the exact modes.  Prints JSON.
"""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import median_time, np  # noqa: E402

import hisride  # noqa: E402
from hisride.car.model import dynamic_stiffness, frf, road_forcing  # noqa: E402


def main():
    car = hisride.preset("full_car_roll_his")
    freqs = np.linspace(0.0, 20.0, 10_000)
    s_all = 2j * np.pi * freqs

    def baseline():
        out = np.empty((freqs.size, 7, 4), complex)
        for k, s in enumerate(s_all):
            out[k] = np.linalg.solve(dynamic_stiffness(car, [s])[0], road_forcing(car, [s])[0])
        return out

    t_fast = median_time(lambda: frf(car, freqs), repeat=20)
    t_base = median_time(baseline, repeat=1, warmup=0)
    assert np.allclose(baseline(), frf(car, freqs), rtol=1e-9, atol=1e-12)
    t_stiff = median_time(lambda: hisride.stiffness(car), repeat=20)
    t_modes = median_time(lambda: hisride.exact_modes(car), repeat=3, warmup=1)
    from hisride.car.lti import car_lti, car_lti_order
    order = car_lti_order(car)
    t_lti = median_time(lambda: car_lti(car, order.branches, order.segments), repeat=20)
    t_order = median_time(lambda: car_lti_order(car), repeat=5)
    from hisride.car.ride import car_rms_table
    fleet_cars = hisride.car_fleet(car).cars
    three = dict(list(fleet_cars.items())[:3])
    t_rms = median_time(lambda: car_rms_table(three, hisride.Road(), (10.0, 30.0)), repeat=3,
                        warmup=1)
    from hisride.car.h2 import car_rms_h2_table, modal_plant
    from hisride.car.ride import car_response_psd
    systems = {n: car_lti(c) for n, c in three.items()}
    t_h2 = median_time(lambda: car_rms_h2_table(three, hisride.Road(), (10.0, 30.0),
                                                systems=systems), repeat=5, warmup=1)
    plants = {n: modal_plant(c, systems[n]) for n, c in three.items()}
    from hisride.car.h2 import car_rms_h2
    t_h2_speeds = median_time(lambda: [car_rms_h2(c, hisride.Road(), v, plant=plants[n])
                                       for n, c in three.items() for v in (10.0, 30.0)],
                              repeat=5, warmup=1)
    f_grid = np.linspace(0.0, 20.0, 200_001)

    def simpson_table():
        from scipy.integrate import simpson
        # the PSDs vanish at f = 0 (the car rides quasi-statically on the road), where
        # the road's own PSD is infinite: the first sample is their limit, 0
        def rms(p):
            return float(np.sqrt(simpson(np.concatenate([[0.0], p]), x=f_grid)))
        return {n: {f"{v:g}": {k: rms(p) for k, p in
                               car_response_psd(c, hisride.Road(), v, f_grid[1:]).items()}
                    for v in (10.0, 30.0)} for n, c in three.items()}

    t_simpson = median_time(simpson_table, repeat=1, warmup=0)
    quad = car_rms_table(three, hisride.Road(), (10.0, 30.0))
    h2 = car_rms_h2_table(three, hisride.Road(), (10.0, 30.0), systems=systems)
    simp = simpson_table()
    worst_h2 = max(abs(h2[n][v][k] / q - 1) for n in quad for v in quad[n]
                   for k, q in quad[n][v].items())
    worst_simpson = max(abs(simp[n][v][k] / q - 1) for n in quad for v in quad[n]
                        for k, q in quad[n][v].items())
    import control
    t_ss_frf = median_time(lambda: control.frequency_response(
        car_lti(car, order.branches, order.segments), 2 * np.pi * freqs[1:1001]), repeat=3)
    print(json.dumps({
        "benchmark": "exact_frf_full_car_roll_his_10k",
        "n_freq": freqs.size,
        "hisride_ms": 1e3 * t_fast,
        "goal_ms": 30.0,
        "baseline_per_frequency_solve_ms": 1e3 * t_base,
        "speedup_vs_baseline": t_base / t_fast,
        "stiffness_table_ms": 1e3 * t_stiff,
        "exact_modes_ms": 1e3 * t_modes,
        "lti_build_ms": 1e3 * t_lti,
        "lti_build_goal_ms": 15.0,
        "lti_states": order.n_states,
        "lti_order_search_ms": 1e3 * t_order,
        "control_frequency_response_1000_ms": 1e3 * t_ss_frf,
        "rms_table_quadrature_3cars_2speeds_ms": 1e3 * t_rms,
        "rms_table_quadrature_goal_ms": 500.0,
        "rms_table_h2_3cars_2speeds_ms": 1e3 * t_h2,
        "rms_table_h2_goal_ms": 150.0,
        "rms_table_h2_per_speed_part_ms": 1e3 * t_h2_speeds,
        "rms_table_simpson_200001_ms": 1e3 * t_simpson,
        "h2_vs_quadrature_max_rel_diff": worst_h2,
        "simpson_vs_quadrature_max_rel_diff": worst_simpson,
    }, indent=2))


if __name__ == "__main__":
    main()
