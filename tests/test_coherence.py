"""Road coherence choices: isotropic (default), full (identical tracks), none (independent)."""
import numpy as np
import pytest
from scipy import integrate

import hisride
from hisride.road import COHERENCES, spectral_matrix, track_coherence


@pytest.fixture(scope="module")
def tables(car):
    out = {}
    for coh in COHERENCES:
        road = hisride.Road(coherence=coh)
        out[coh] = (hisride.rms_quadrature(car, road, 20.0),
                    hisride.rms_h2(hisride.ride_system(car, road, 20.0), (0.0, 20.0)))
    return out


def test_coherence_values():
    road = hisride.Road()
    kappa = np.array([0.0, 0.05, 0.5, 5.0])
    assert np.all(track_coherence(hisride.Road(coherence="full"), kappa, 1.5) == 1)
    assert np.all(track_coherence(hisride.Road(coherence="none"), kappa, 1.5) == 0)
    iso = track_coherence(road, kappa, 1.5)
    assert iso[0] == 1 and np.all(np.diff(iso) < 0) and iso[-1] < 1e-3
    with pytest.raises(hisride.ParameterError, match="coherence"):
        hisride.Road(coherence="partial")


@pytest.mark.parametrize("coh", COHERENCES)
def test_h2_and_quadrature_agree_for_every_coherence(tables, coh):
    quad, h2 = tables[coh]
    for key in ("bounce_acc_wk", "tyre_force_left", "deflection_left"):
        assert h2[key] == pytest.approx(quad[key], rel=0.02)
    if coh != "full":
        assert h2["roll_acc_we"] == pytest.approx(quad["roll_acc_we"], rel=0.02)


def test_identical_tracks_do_not_roll_a_symmetric_car(tables):
    quad, h2 = tables["full"]
    assert quad["roll_acc_we"] < 1e-9 * quad["bounce_acc_wk"]
    assert h2["roll_acc_we"] < 1e-6 * h2["bounce_acc_wk"]


def test_coherence_orders_the_responses(tables):
    """More coherent tracks: more bounce, less roll (isotropy lies in between)."""
    bounce = [tables[c][0]["bounce_acc_wk"] for c in ("none", "isotropic", "full")]
    roll = [tables[c][0]["roll_acc_we"] for c in ("full", "isotropic", "none")]
    assert bounce[0] < bounce[1] < bounce[2]
    assert roll[0] < roll[1] < roll[2]


def test_independent_tracks_add_their_mean_squares(car, tables):
    """With no coherence the mean square is the sum over the two tracks of
    |H_track|^2 G: integrated here independently on a fine Simpson grid."""
    road = hisride.Road(coherence="none")
    f = np.linspace(1e-3, 20.0, 40001)
    h = hisride.output_frf(car, f)                   # (n, 6, 2)
    g = spectral_matrix(road, f, 20.0, car.body.track_width)[:, 0, 0]
    ms = integrate.simpson((np.abs(h) ** 2).sum(axis=2) * g[:, None], x=f, axis=0)
    quad = tables["none"][0]
    for i, key in enumerate(hisride.OUTPUTS):
        assert np.sqrt(ms[i]) == pytest.approx(quad[key], rel=2e-3)


def test_road_json_keeps_the_first_wave_form():
    assert hisride.Road().as_dict() == {"c": 50e-8, "w": 1.25, "sided": "one"}
    assert hisride.Road(coherence="none").as_dict()["coherence"] == "none"


def test_synthesised_independent_tracks_are_uncorrelated(car):
    road = hisride.Road(coherence="none")
    _, _, xidot = hisride.road.profiles(road, car.body.track_width, 20.0, 200.0, 100.0,
                                        np.random.default_rng(3), f_max=20.0)
    # the road velocities: their PSD (~ f^-0.5) spreads the variance over ~4000
    # lines, so the sample correlation of independent tracks is ~ 0.02 (the
    # heights' variance sits in a few low lines and their correlation is noisy)
    assert abs(np.corrcoef(xidot)[0, 1]) < 0.1
    coherent = hisride.road.profiles(hisride.Road(coherence="full"), car.body.track_width,
                                     20.0, 200.0, 100.0, np.random.default_rng(3), f_max=20.0)[2]
    np.testing.assert_allclose(coherent[0], coherent[1], rtol=0, atol=1e-15)


def test_cli_coherence_flag(capsys):
    import json
    from hisride.cli import main
    assert main(["rms", "--speed", "20", "--coherence", "full", "--iso-class", "C",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["road"]["coherence"] == "full" and data["road"]["w"] == 1.0
    his = data["vehicles"]["his"]["20"]
    assert his["roll_acc_we"] < 1e-9 * his["bounce_acc_wk"]
