"""The ride-band reduced model (hisride.reduce): bound against the exact model,
poles, static gain, roll-off, conditioning, discretisation, errors."""
import numpy as np
import pytest

import control
import hisride
from hisride.accuracy import accuracy
from hisride.mechanics import DOFS
from hisride.reduce import FAST_FACTOR, reduce, reduce_for, reduction
from hisride.vehicle import OUTPUTS, output_frf

from plausible import plausible_car
from variants import asymmetric, long_thin

BAND = (0.0, 20.0)
LIMIT = FAST_FACTOR * 2 * np.pi * BAND[1]


def _cars():
    car = hisride.typical()
    return [car, long_thin(car), asymmetric(car)] + [
        plausible_car(np.random.default_rng(seed), name=f"plausible-seed{seed}")
        for seed in (1, 2, 3)]


CARS = _cars()


@pytest.fixture(scope="module", params=range(len(CARS)), ids=[c.name for c in CARS])
def case(request):
    car = CARS[request.param]
    full = hisride.lti(car)
    return car, full, reduction(full, car, BAND)


def _dc(sys):
    a, b, c, d = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    return d - c @ np.linalg.solve(a, b)


def _cfrf(sys, w):
    a, b, c, d = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    x = np.linalg.solve(1j * w[:, None, None] * np.eye(a.shape[0]) - a,
                        np.broadcast_to(b, (w.size,) + b.shape))
    return c @ x + d


def _dfrf(sysd, w):
    a, b, c, d = (np.asarray(x) for x in (sysd.A, sysd.B, sysd.C, sysd.D))
    z = np.exp(1j * w * sysd.dt)
    x = np.linalg.solve(z[:, None, None] * np.eye(a.shape[0]) - a,
                        np.broadcast_to(b, (w.size,) + b.shape))
    return c @ x + d


def test_within_bound_against_exact(case):
    car, full, red = case
    acc = accuracy(car, BAND, sys=red.sys)          # the library's own check, exact model
    assert acc.within(), (acc.max_mag, acc.max_phase_deg, acc.worst())
    assert acc.n_states == red.n_states < full.nstates
    assert red.reference == "exact" and red.within()


def test_poles_stable_and_below_limit(case):
    _, _, red = case
    p = control.poles(red.sys)
    assert np.all(p.real < 0)
    assert np.max(np.abs(p)) <= LIMIT * (1 + 1e-9)
    assert red.fast_limit_rad_s == pytest.approx(LIMIT)


def test_static_gain_matches_full(case):
    _, full, red = case
    g0, g0r = _dc(full), _dc(red.sys)
    # per output, relative to its largest response over the band (a static
    # pressure is zero: its DC gain is round-off of the 1e6 Pa/m band response)
    scale = np.abs(_cfrf(full, 2 * np.pi * np.linspace(0, 20, 201))).max(axis=(0, 2))[:, None]
    assert np.all(np.abs(g0r - g0) <= 1e-6 * np.where(scale > 0, scale, 1.0))


def test_signals_kept_states_renamed(case):
    _, full, red = case
    assert red.sys.input_labels == full.input_labels
    assert red.sys.output_labels == full.output_labels
    assert red.sys.state_labels == [f"red_{i}" for i in range(red.n_states)]
    assert red.sys.name == full.name


def test_conditioning(case):
    _, full, red = case
    assert red.cond_full == pytest.approx(np.linalg.cond(np.asarray(full.A)))
    assert red.cond_full > 1e6
    assert np.linalg.cond(np.asarray(red.sys.A)) < 1e3


def test_rolls_off_above_band(case):
    """Over 20-100 Hz every entry of T and H stays below 1.1 x the larger of the
    exact and the full model's maximum there, plus 1 % of its band maximum."""
    _, _, red = case
    assert red.rolloff <= 1.0


def test_canonical_accelerations_roll_off_against_exact_alone():
    """|H_red| <= 1.1 max |H_exact| over 20-100 Hz for the two body accelerations."""
    car = hisride.typical()
    red = reduce(hisride.lti(car), car)
    f = np.linspace(20.0, 100.0, 401)
    h_ex = output_frf(car, f)
    w = 2 * np.pi * f
    g = _cfrf(red, w)
    rows = [red.output_labels.index(n) for n in OUTPUTS]
    h_red = g[:, rows, :2] + 1j * w[:, None, None] * g[:, rows, 2:4]
    for k, name in enumerate(OUTPUTS[:2]):
        assert name.endswith("_acc")
        assert np.all(np.abs(h_red[:, k]).max(axis=0) <= 1.1 * np.abs(h_ex[:, k]).max(axis=0))


def test_canonical_order_and_numbers():
    car = hisride.typical()
    red = reduction(hisride.lti(car), car)
    assert (red.n_full, red.n_slow, red.n_states) == (34, 28, 17)
    assert red.cond_reduced < 300 and red.cond_full > 1e7
    assert np.all(np.diff(red.hsv) <= 0)


def test_reduce_for_and_reduce_agree():
    car = hisride.typical()
    a = reduce_for(car)
    b = reduce(hisride.lti(car), car)
    w = 2 * np.pi * np.linspace(0, 20, 51)
    assert np.allclose(_cfrf(a, w), _cfrf(b, w))


def test_without_vehicle_against_full_model():
    car = hisride.typical()
    full = hisride.lti(car)
    red = reduction(full, band_hz=BAND)
    assert red.reference == "full" and red.within()
    w = 2 * np.pi * np.linspace(0, 20, 401)
    g, gr = _cfrf(full, w), _cfrf(red.sys, w)
    peak = np.abs(g).max(axis=0)
    live = peak > 1e-9 * peak.max()
    assert np.max((np.abs(gr - g).max(axis=0) / np.where(live, peak, 1))[live]) <= 0.0101


def test_conventional_car_unchanged():
    conv = hisride.equivalent(hisride.typical(), "roll").vehicle
    assert conv.hydraulics is None
    full = hisride.lti(conv)
    red = reduction(full, conv)
    assert red.sys is full and red.n_states == full.nstates == 8
    assert red.within()


# ------------------------------------------------------------ discretisation

def _ride_rows(sys):
    return [sys.output_labels.index(n) for n in list(DOFS) + list(OUTPUTS)]


def _disc_error(cont, disc, w, hold=False):
    """max |G_d(e^{jwT}) - G_ref(jw)| / max |G(jw)| per ride entry (xi inputs),
    G_ref = G, or for ZOH (G - D) (1 - e^{-jwT}) / (jwT) + D (the hold)."""
    rows = _ride_rows(cont)
    g = _cfrf(cont, w)[:, rows, :2]
    gd = _dfrf(disc, w)[:, rows, :2]
    if hold:
        t = disc.dt
        h = np.ones_like(w, dtype=complex)
        h[w > 0] = (1 - np.exp(-1j * w[w > 0] * t)) / (1j * w[w > 0] * t)
        d = np.asarray(cont.D)[rows][:, :2]
        g = (g - d) * h[:, None, None] + d
    peak = np.abs(_cfrf(cont, w)[:, rows, :2]).max(axis=0)
    return float(np.max(np.abs(gd - g).max(axis=0) / peak))


@pytest.fixture(scope="module")
def canonical_pair():
    car = hisride.typical()
    full = hisride.lti(car)
    return full, reduce(full, car)


W_BAND = 2 * np.pi * np.linspace(0.0, 20.0, 401)


@pytest.mark.parametrize("dt", [1e-3])
def test_tustin_1ms_within_2_percent(canonical_pair, dt):
    full, red = canonical_pair
    assert _disc_error(red, red.sample(dt, method="tustin"), W_BAND) < 0.02
    # the full model discretises as well: its stiffness shows in cond(A_d), not the FRF
    assert _disc_error(full, full.sample(dt, method="tustin"), W_BAND) < 0.02
    assert np.linalg.cond(np.asarray(red.sample(dt, method="tustin").A)) < 10
    assert np.linalg.cond(np.asarray(full.sample(dt, method="tustin").A)) > 1e3


def test_zoh_1ms_within_2_percent_of_held_response(canonical_pair):
    full, red = canonical_pair
    for sys in (red, full):
        assert _disc_error(sys, sys.sample(1e-3, method="zoh"), W_BAND, hold=True) < 0.02


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_5ms_reduced_discretises_like_full(canonical_pair, method):
    """At 5 ms neither model is within 2 % over 0-20 Hz (Tustin warps 20 Hz by
    3.4 %; ZOH aliases the 220-250 Hz fluid modes past the 100 Hz Nyquist
    frequency): the reduction does not make it worse."""
    full, red = canonical_pair
    hold = method == "zoh"
    e_full = _disc_error(full, full.sample(5e-3, method=method), W_BAND, hold)
    e_red = _disc_error(red, red.sample(5e-3, method=method), W_BAND, hold)
    assert e_red <= e_full + 0.005


# -------------------------------------------------------------------- errors

def test_errors():
    car = hisride.typical()
    full = hisride.lti(car)
    with pytest.raises(hisride.ParameterError):
        reduction("not a system")
    with pytest.raises(hisride.ParameterError):
        reduction(full.sample(1e-3))
    with pytest.raises(hisride.ParameterError):
        reduction(full, car, band_hz=(0.0, np.inf))
    with pytest.raises(hisride.ParameterError):
        reduction(full, car, fast_factor=0.5)
    with pytest.raises(hisride.ParameterError):
        reduction(full, "car")
    with pytest.raises(hisride.ParameterError):
        reduce_for("car")
    unstable = control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(hisride.ModelError):
        reduction(unstable)


def test_no_order_meets_bound_names_best():
    """Residualising the fluid modes (limit 5 x 20 Hz, below their 220-250 Hz)
    costs more than the bound: a ModelError naming the best model's error."""
    car = hisride.typical()
    with pytest.raises(hisride.ModelError, match=r"the best \(\d+ states\) is .*worst at"):
        reduction(hisride.lti(car), car, fast_factor=5.0)


@pytest.mark.parametrize("index", [0, 2, 3])
def test_batched_screen_equals_each_candidate_judged_alone(index):
    """The order search screens all orders of a batch on one padded, batched
    eigen-decomposition, the rate inputs folded into the height form and any
    fast mode replaced by its static gain; each candidate split by fast_split
    and judged alone on the same coarse points must read the same excess
    (1e-9: two algebraically equal evaluations, rounding only), and an
    unstable one must read inf."""
    from hisride.reduce import construct as red
    from hisride.reduce import judge
    car = CARS[index]
    full = hisride.lti(car)
    a, b, c, d = (np.asarray(x, dtype=float) for x in (full.A, full.B, full.C, full.D))
    ref = judge._Reference(car, (full.input_labels, full.output_labels), (a, b, c, d),
                           BAND, 2001)
    a1, b1, c1, d1, _ = red.fast_split(a, b, c, d, LIMIT)
    ab, bb, cb, _ = red._balance(a1, b1, c1, *red._scales(a1, b1, c1, d1, BAND))
    cands = [red._spa(ab, bb, cb, d1, r) for r in range(ab.shape[0] + 1)]
    screened = ref.screen(cands, LIMIT, 0.01, 1.0)
    n_split = 0
    for cand, got in zip(cands, screened):
        split = red.fast_split(*cand, LIMIT)
        n_split += split[4] > 0
        lam = np.linalg.eigvals(split[0]) if split[0].size else np.zeros(0)
        if np.any(lam.real >= 0):
            assert got == np.inf
            continue
        alone = judge._excess(*ref.judge(*split[:4], coarse=True), 0.01, 1.0)
        assert got == pytest.approx(alone, rel=1e-9)
    if index == 0:
        assert n_split >= 2      # the canonical car's search has candidates with fast poles
    # lti's kick-free state takes no road rate into A's states (B_1 = 0); any
    # other realisation may: random stable candidates with B_1 != 0 and fast
    # poles (the residualised mode's s-term on the rate inputs)
    rng = np.random.default_rng(index)
    p, m = c.shape[0], b.shape[1]
    randoms = []
    for n in (3, 5, 8):
        poles = -np.r_[rng.uniform(5.0, 400.0, n - 1), rng.uniform(1.5, 4.0) * LIMIT]
        q = np.linalg.qr(rng.standard_normal((n, n)))[0]
        randoms.append((q @ np.diag(poles) @ q.T, rng.standard_normal((n, m)),
                        rng.standard_normal((p, n)), rng.standard_normal((p, m))))
    for cand, got in zip(randoms, ref.screen(randoms, LIMIT, 0.01, 1.0)):
        split = red.fast_split(*cand, LIMIT)
        assert split[4] == 1
        assert got == pytest.approx(
            judge._excess(*ref.judge(*split[:4], coarse=True), 0.01, 1.0), rel=1e-9)


def test_eigenbasis_inverse_one_or_a_stack_and_singular():
    """eigenbasis_inverse: V^-1 and ||V||_1 ||V^-1||_1 equal numpy's own for one
    matrix and for each matrix of a stack; a singular V (no eigenbasis) reads
    an infinite condition number without spoiling the others of its stack."""
    from hisride.eigen import eigenbasis_inverse
    v = np.random.default_rng(3).standard_normal((5, 5))
    inv, cond = eigenbasis_inverse(v)
    np.testing.assert_allclose(inv, np.linalg.inv(v), rtol=1e-12)
    assert cond == pytest.approx(np.linalg.norm(v, 1) * np.linalg.norm(np.linalg.inv(v), 1),
                                 rel=1e-12)
    singular = np.ones((5, 5))
    inv_s, cond_s = eigenbasis_inverse(np.stack([v, singular, np.zeros((5, 5))]))
    assert cond_s[0] == pytest.approx(cond, rel=1e-12) and np.isinf(cond_s[1:]).all()
    np.testing.assert_allclose(inv_s[0], inv, rtol=1e-12)
    assert np.isinf(eigenbasis_inverse(singular)[1])
