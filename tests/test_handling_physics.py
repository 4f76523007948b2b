"""Independent physics checks of the handling model (hisride.car.loads,
hisride.handling): closed forms derived here from first principles, compared
with the code.  Conventions (ISO 8855): x forward, y left, z up; roll theta > 0
left side up; a_y > 0 a left turn; the lateral load transfer of an axle is
Delta F = (F_right - F_left) / 2, tyre force positive = more compression.

Derivations used throughout
---------------------------
Roll stiffness of a suspension (rigid wheels).  A body roll theta extends the
strut at lateral offset y by y theta, so a spring k stores 1/2 k (y theta)^2:
it contributes k y^2 [N m/rad].  A bar of rate k between the two struts of an
axle of track T (y = +T/2, -T/2) sees e_l - e_r = T theta and stores
1/2 k (T theta)^2: it contributes k T^2.

Roll axis.  The roll centres of the axles at heights h_f, h_r (x = x_f, x_r)
define a line; at the CG (x = 0) its height is h_rc = (b h_f + a h_r) / L,
a = x_f, b = -x_r, L = a + b, and h_r = h - h_rc is the CG's arm above it.
The lateral link force on the sprung mass splits over the axles by the same
lever rule (yaw moment balance of the body): m_s,f = m_s b / L,
m_s,r = m_s a / L.

Roll equilibrium (rigid tyres), moments about the roll axis:
    K theta = m_s h_r a_y + m_s g h_r theta
 -> theta / a_y = m_s h_r / (K - m_s g h_r).

Compliant tyres, left-right symmetric car (antisymmetric loading: no heave,
no pitch).  Per axle a: suspension roll stiffness K_a (above), tyre roll
stiffness K_t,a = sum k_t y^2 = k_t T^2 / 2, and the geometric couple
G_a a_y = (m_s,a h_rc,a + sum_axle m_u h_u) a_y carried by the links and the
wheels straight to the tyres.  With theta_w,a the roll of the axle's wheel
pair (right wheel down > 0):
    wheel pair:  K_t,a theta_w,a = K_a (theta - theta_w,a) + G_a a_y
    body:        sum_a K_a (theta - theta_w,a) = m_s h_r a_y + m_s g h_r theta
 -> theta_w,a = (K_a theta + G_a a_y) / (K_a + K_t,a)
    theta / a_y = [m_s h_r + sum K_a G_a / (K_a + K_t,a)]
                  / [sum K_a K_t,a / (K_a + K_t,a) - m_s g h_r]
    T_a Delta F_a = K_t,a theta_w,a.

Moment balance about the ground line (whole car, steady turn): the tyres'
moment sum_a T_a Delta F_a balances the inertial couples m_s h a_y and
sum m_u h_u a_y plus gravity acting on the CG moved sideways by h_r theta:
    sum_a T_a Delta F_a = m_s (h a_y + g h_r theta) + sum_i m_u,i h_u,i a_y.

Dynamic roll, roll-plane half-car with rigid tyres: the body turns about the
roll axis, inertia I_x + m_s h_r^2 (parallel axes), dampers c at y give
C_roll = sum c y^2 (same argument as for springs):
    theta / a_y = m_s h_r / (K - m_s g h_r - w^2 (I_x + m_s h_r^2) + j w C_roll).
With compliant tyres a second DOF, the wheel pair's roll theta_w with
inertia I_w = sum m_u y^2 and tyre roll damping C_t = sum c_t y^2:
    (I_x + m_s h_r^2) s^2 theta + (C s + K)(theta - theta_w) - m_s g h_r theta = m_s h_r a_y
    I_w s^2 theta_w + (C_t s + K_t) theta_w - (C s + K)(theta - theta_w) = G a_y.

Bicycle model (h_r = 0: roll does not feed the yaw plane), reference O the
whole car's mass centre, a and b its distances to the axles, states v
(lateral velocity of O) and r:
    m (vdot + V r) = F_f + F_r,  I_O rdot = a F_f - b F_r,
    F_f = C_f (delta - (v + a r) / V),  F_r = -C_r (v - b r) / V.
Steady state: F_f = m_f V r, F_r = m_r V r (m_f = m b / L, m_r = m a / L;
for a body of CG at x = 0 and unsprung masses at the axles this is
m_f = m_s b_s / L + m_u,front), so alpha_f - alpha_r = delta - L r / V gives
    delta = L r / V + K V r,  K = m_f / C_f - m_r / C_r,
    r / delta = V / (L + K V^2),  beta = v / V = r (b / V - m_r V / C_r).

Load-sensitive tyres (the CarCorner docstring's definition):
C(F) = C_0 (F / F_0) (1 - eps (F - F_0)).  On an axle with loads F_0 +- Delta:
C_axle = C_0 [(1 + Delta/F_0)(1 - eps Delta) + (1 - Delta/F_0)(1 + eps Delta)]
       = 2 C_0 (1 - eps Delta^2 / F_0): the axle loses cornering stiffness with
the square of its load transfer, so more front transfer -> more understeer;
with eps = 0 the sum is 2 C_0 whatever the transfer.
"""

import dataclasses

import control
import numpy as np
import pytest

import hisride
from hisride.car import AntiRollBar, Car, CarBody, CarCorner
from hisride.car.io import preset
from hisride.car.loads import body_loads, loaded_response
from hisride.car.lti import car_lti
from hisride.handling import (as_car, handling_table, roll_frf, roll_response, step_steer,
                              understeer_gradient)
from hisride.handling.static import axle_table

G = 9.80665
DEG = 180.0 / np.pi


# --- car builders -------------------------------------------------------------------


def full_car(*, ms=1200.0, ix=400.0, iy=1800.0, h=0.55, xf=1.2, xr=-1.5, tf=1.50, tr=1.45,
             ks=(20e3, 18e3), cs=(0.0, 0.0), bars=(15e3, 8e3), kt=2e5, ct=0.0, mu=(45.0, 40.0),
             hrc=(0.05, 0.12), hu=(0.30, 0.31), cy=(6e4, 6e4), eps=(0.0, 0.0), iz=None,
             name="physics"):
    """A left-right symmetric four-corner car; per-axle tuples are (front, rear)."""
    corners = []
    for j, (ax, x, t) in enumerate((("f", xf, tf), ("r", xr, tr))):
        for side, sign in (("l", 1.0), ("r", -1.0)):
            corners.append(CarCorner(ax + side, x, sign * t / 2, mu[j], kt, ct, ks[j], cs[j],
                                     roll_centre_height=hrc[j], cornering_stiffness=cy[j],
                                     load_sensitivity=eps[j], unsprung_cg_height=hu[j]))
    return Car(name, CarBody(ms, roll_inertia=ix, pitch_inertia=iy, cg_height=h, yaw_inertia=iz),
               tuple(corners), (AntiRollBar(("fl", "fr"), bars[0]),
                                AntiRollBar(("rl", "rr"), bars[1])))


def with_dampers(car, c):
    return dataclasses.replace(car, name=car.name + "-damped", corners=tuple(
        dataclasses.replace(k, damper=c) for k in car.corners))


def _axle_groups(car):
    """Corners grouped by x, front first (my own grouping, not hisride.car.loads.axles)."""
    xs = sorted({c.x for c in car.corners}, reverse=True)
    return [[c for c in car.corners if c.x == x] for x in xs]


def _hu(c):
    return 0.3 if c.unsprung_cg_height is None else c.unsprung_cg_height


def _hrc(c):
    return 0.0 if c.roll_centre_height is None else c.roll_centre_height


def roll_axis(car):
    """(h_rc at the CG, h_r, sprung share per axle) by the lever rule."""
    groups = _axle_groups(car)
    if len(groups) == 1:
        return _hrc(groups[0][0]), car.body.cg_height - _hrc(groups[0][0]), [1.0]
    a, b = groups[0][0].x, -groups[1][0].x
    shares = [b / (a + b), a / (a + b)]
    hrc = shares[0] * _hrc(groups[0][0]) + shares[1] * _hrc(groups[1][0])
    return hrc, car.body.cg_height - hrc, shares


def suspension_roll_stiffness(car, group):
    """Springs k y^2 plus bars k T^2 on this axle [N m/rad]."""
    names = {c.name for c in group}
    k = sum(c.spring_stiffness * c.y ** 2 for c in group)
    for bar in car.anti_roll_bars:
        if set(bar.corners) <= names:
            ya, yb = (car.corner(n).y for n in bar.corners)
            k += bar.stiffness * (ya - yb) ** 2
    return k


def series_roll(car):
    """Compliant-tyre static roll of a symmetric conventional car (module docstring):
    theta per unit a_y [rad/(m/s^2)] and per axle (T, K_a, T Delta F per unit a_y)."""
    ms = car.body.mass
    _, hr, shares = roll_axis(car)
    num, den = ms * hr, -ms * G * hr
    per = []
    for group, share in zip(_axle_groups(car), shares):
        ka = suspension_roll_stiffness(car, group)
        kt = sum(c.tyre_stiffness * c.y ** 2 for c in group)
        ga = share * ms * _hrc(group[0]) + sum(c.unsprung_mass * _hu(c) for c in group)
        num += ka * ga / (ka + kt)
        den += ka * kt / (ka + kt)
        per.append((ka, kt, ga, group[0].y - group[-1].y))
    theta = num / den
    axles = [(t, ka, kt * (ka * theta + ga) / (ka + kt)) for ka, kt, ga, t in per]
    return theta, axles


# --- 1. static roll gradient --------------------------------------------------------


def test_static_roll_gradient_rigid_tyres_closed_form():
    car = full_car(kt=1e10)
    ms, h = car.body.mass, car.body.cg_height
    # lever rule by hand: a = 1.2, b = 1.5, L = 2.7
    hrc = (1.5 * 0.05 + 1.2 * 0.12) / 2.7
    assert roll_axis(car)[0] == pytest.approx(hrc, rel=1e-12)
    hr = h - hrc
    # springs: 2 k (T/2)^2 per axle; bars: k T^2
    k_roll = (2 * 20e3 * 0.75 ** 2 + 2 * 18e3 * 0.725 ** 2 + 15e3 * 1.50 ** 2 + 8e3 * 1.45 ** 2)
    expected = ms * hr / (k_roll - ms * G * hr) * DEG * G                 # deg/g
    got = handling_table(car).roll_gradient_deg_per_g
    # Tolerance 1e-4 relative: the only neglected effect is the tyres' roll
    # compliance, K_roll / K_tyre ~ 9.2e4 / (1e10 * 1.5^2 / 2) ~ 1e-5.  A
    # missing gravity term would be ~ m_s g h_r / K ~ 6 % off, a wrong h_r more.
    assert got == pytest.approx(expected, rel=1e-4)
    assert expected == pytest.approx(3.6560, abs=1e-4)                   # the number reported


def test_static_roll_and_axle_table_with_compliant_tyres_series_model():
    """Extra: tyres 2e5 N/m (tyre roll compliance ~20 % of the suspension's):
    the two-level series model of the module docstring, exact for a
    left-right symmetric conventional car; also the per-axle suspension roll
    stiffness K_a and load transfers of the table."""
    car = full_car(kt=2e5)
    theta, axles = series_roll(car)
    tab = handling_table(car)
    # Tolerance 1e-9: same linear statics, only rounding differs.
    assert tab.roll_gradient_deg_per_g == pytest.approx(theta * DEG * G, rel=1e-9)
    for name, (t, ka, moment) in zip(("front", "rear"), axles):
        assert tab.roll_stiffness[name] == pytest.approx(ka, rel=1e-9)
        assert tab.load_transfer_per_g[name] == pytest.approx(moment / t * G, rel=1e-9)
    # and the tyres do soften the car noticeably (the check above is not vacuous)
    theta_rigid = series_roll(full_car(kt=1e10))[0]
    assert theta / theta_rigid > 1.05


# --- 2. moment balance about the ground line ------------------------------------------


def _moment_balance(car):
    t = axle_table(car)
    lhs = sum(a["track"] * a["transfer"] for a in t["axles"].values())
    _, hr, _ = roll_axis(car)
    ms, h = car.body.mass, car.body.cg_height
    rhs = ms * (h + G * hr * t["theta"]) + sum(c.unsprung_mass * _hu(c) for c in car.corners)
    return lhs, rhs


def _random_car(seed):
    """Left-right asymmetric springs, wheels and unsprung heights, different
    tracks, a lateral CG offset d common to both axles (the ground line under
    the CG), compliant tyres."""
    rng = np.random.default_rng(seed)
    d = rng.uniform(-0.05, 0.05)
    xf, xr = rng.uniform(1.0, 1.5), -rng.uniform(1.2, 1.7)
    corners = []
    for ax, x, t, hrc in (("f", xf, rng.uniform(1.4, 1.6), rng.uniform(0.0, 0.15)),
                          ("r", xr, rng.uniform(1.4, 1.6), rng.uniform(0.0, 0.15))):
        for side, sign in (("l", 1.0), ("r", -1.0)):
            corners.append(CarCorner(
                ax + side, x, sign * t / 2 - d, rng.uniform(30, 60), rng.uniform(1.5e5, 3e5),
                rng.uniform(0, 300), rng.uniform(15e3, 30e3), rng.uniform(500, 3000),
                roll_centre_height=hrc, unsprung_cg_height=rng.uniform(0.25, 0.35)))
    bars = (AntiRollBar(("fl", "fr"), rng.uniform(0, 3e4)),
            AntiRollBar(("rl", "rr"), rng.uniform(0, 3e4)))
    body = CarBody(rng.uniform(900, 1600), roll_inertia=rng.uniform(300, 600),
                   pitch_inertia=rng.uniform(1500, 2500), cg_height=rng.uniform(0.45, 0.65))
    return Car(f"random{seed}", body, tuple(corners), bars)


@pytest.mark.parametrize("which", ["full_car_roll_his", "typical_his_half_car",
                                   "random0", "random1", "random2"])
def test_moment_balance_about_the_ground_line(which):
    if which == "full_car_roll_his":
        car = preset(which)
    elif which == "typical_his_half_car":
        car = as_car(hisride.typical())
    else:
        car = _random_car(int(which[-1]))
    lhs, rhs = _moment_balance(car)
    # Tolerance 1e-9 relative: an exact identity of the statics (the internal
    # spring, bar and HIS forces cancel in the moment sum); rounding only.
    assert lhs == pytest.approx(rhs, rel=1e-9)


def test_moment_balance_through_the_table_per_g():
    car = preset("full_car_roll_his")
    tab = handling_table(car)
    tracks = {"front": 1.48, "rear": 1.48}
    lhs = sum(tracks[a] * v for a, v in tab.load_transfer_per_g.items())      # N m / g
    _, hr, _ = roll_axis(car)
    theta = tab.roll_gradient_deg_per_g / DEG                              # rad / g
    rhs = (car.body.mass * (car.body.cg_height * G + G * hr * theta)
           + sum(c.unsprung_mass * _hu(c) for c in car.corners) * G)
    assert lhs == pytest.approx(rhs, rel=1e-9)


# --- 3. load-transfer distribution -------------------------------------------------


def _identical_axles(xf, xr, hrc):
    return full_car(kt=1e10, xf=xf, xr=xr, tf=1.5, tr=1.5, ks=(20e3, 20e3), bars=(1e4, 1e4),
                    mu=(40.0, 40.0), hrc=hrc, hu=(0.0, 0.0))


def test_equal_axles_midway_cg_share_half():
    car = _identical_axles(1.3, -1.3, (0.0, 0.0))
    tab = handling_table(car)
    assert tab.roll_stiffness["front"] == pytest.approx(tab.roll_stiffness["rear"], rel=1e-12)
    # by symmetry front <-> rear; tolerance: rounding
    assert tab.front_load_transfer_share == pytest.approx(0.5, abs=1e-12)
    # roll centres and unsprung centres on the ground: nothing geometric
    assert all(abs(v) < 1e-9 for v in tab.geometric_transfer_per_g.values())


def test_geometric_transfer_lever_rule_and_share_with_raised_roll_centres():
    xf, xr, hf, hr_ = 1.0, -1.6, 0.06, 0.14
    car = _identical_axles(xf, xr, (hf, hr_))
    tab = handling_table(car)
    ms, T, L = car.body.mass, 1.5, xf - xr
    msf, msr = ms * (-xr) / L, ms * xf / L                     # lever rule
    expected_geo = {"front": msf * G * hf / T, "rear": msr * G * hr_ / T}   # N/g
    for a in ("front", "rear"):
        # Tolerance 1e-12: a closed form, no approximation (h_u = 0).
        assert tab.geometric_transfer_per_g[a] == pytest.approx(expected_geo[a], rel=1e-12)
    # Totals with rigid tyres: T Delta F_a = K_a theta + m_s,a h_rc,a a_y; the
    # share from them.  Tolerance 1e-4: tyre roll compliance ~1e-5 (test 1).
    ka = 2 * 20e3 * 0.75 ** 2 + 1e4 * T ** 2
    _, hr, _ = roll_axis(car)
    theta = ms * hr / (2 * ka - ms * G * hr)                  # per m/s^2
    df = (ka * theta + msf * hf) / T * G
    dr = (ka * theta + msr * hr_) / T * G
    assert tab.load_transfer_per_g["front"] == pytest.approx(df, rel=1e-4)
    assert tab.load_transfer_per_g["rear"] == pytest.approx(dr, rel=1e-4)
    assert tab.front_load_transfer_share == pytest.approx(df / (df + dr), rel=1e-4)
    # the CG nearer the front: more sprung mass on the front links, but the
    # higher rear roll centre wins here (0.615 * 0.06 < 0.385 * 0.14)
    assert tab.front_load_transfer_share < 0.5


# --- 4. dynamic roll ------------------------------------------------------------------

HALF = dict(ms=600.0, ix=250.0, h=0.55, b=0.75, k=16e3, c=1200.0, hrc=0.08, mu=45.0)


def half_car(kt, ct=0.0, hu=0.3):
    p = HALF
    corners = tuple(CarCorner(n, 0.0, s * p["b"], p["mu"], kt, ct, p["k"], p["c"],
                              roll_centre_height=p["hrc"], unsprung_cg_height=hu)
                    for n, s in (("left", 1.0), ("right", -1.0)))
    return Car("half", CarBody(p["ms"], roll_inertia=p["ix"], cg_height=p["h"]), corners)


def one_dof_roll(f):
    p = HALF
    w = 2 * np.pi * np.asarray(f)
    hr = p["h"] - p["hrc"]
    k = 2 * p["k"] * p["b"] ** 2
    c = 2 * p["c"] * p["b"] ** 2
    return p["ms"] * hr / (k - p["ms"] * G * hr - w ** 2 * (p["ix"] + p["ms"] * hr ** 2)
                           + 1j * w * c) * DEG * G                        # deg/g


F_ROLL = np.linspace(0.0, 5.0, 51)


def test_roll_frf_rigid_tyres_is_the_one_dof_roll_model():
    ref = one_dof_roll(F_ROLL)
    got = roll_frf(half_car(1e10), F_ROLL)
    # Tolerance 1e-4 of the peak: with k_t = 1e10 the wheels' roll compliance
    # is K / K_t ~ 1.8e4 / 1.1e10 ~ 2e-6, amplified near the ~1 Hz roll
    # resonance by its quality factor (~2): ~1e-5 (measured 4.5e-6).  Leaving
    # out m_s h_r^2 or j w C_roll would change the peak by tens of per cent.
    assert np.max(np.abs(got - ref)) / np.max(np.abs(ref)) < 1e-4
    assert np.abs(ref).argmax() not in (0, F_ROLL.size - 1)     # the band holds the resonance


def test_roll_frf_compliant_tyres_is_the_two_dof_roll_model():
    """Extra: tyres 1.5e5 N/m, 150 N s/m: body roll + wheel-pair roll."""
    p, kt, ct, hu = HALF, 1.5e5, 150.0, 0.3
    hr = p["h"] - p["hrc"]
    k, c = 2 * p["k"] * p["b"] ** 2, 2 * p["c"] * p["b"] ** 2
    ktr, ctr, iw = 2 * kt * p["b"] ** 2, 2 * ct * p["b"] ** 2, 2 * p["mu"] * p["b"] ** 2
    geo = p["ms"] * p["hrc"] + 2 * p["mu"] * hu
    ref = []
    for f in F_ROLL:
        s = 2j * np.pi * f
        zs = c * s + k
        a = np.array([[(p["ix"] + p["ms"] * hr ** 2) * s ** 2 + zs - p["ms"] * G * hr, -zs],
                      [-zs, iw * s ** 2 + ctr * s + ktr + zs]])
        ref.append(np.linalg.solve(a, [p["ms"] * hr, geo])[0] * DEG * G)
    got = roll_frf(half_car(kt, ct, hu), F_ROLL)
    # Tolerance 1e-9: the same linear model written in roll coordinates.
    assert np.max(np.abs(got - np.array(ref))) / np.max(np.abs(ref)) < 1e-9


# --- 5. LTI = exact --------------------------------------------------------------------


@pytest.fixture(scope="module")
def conventional_damped():
    car = with_dampers(preset("full_car_conventional"), 2500.0)
    loads = body_loads(car)
    return car, loads, car_lti(car, loads=loads)


@pytest.fixture(scope="module")
def his_damped():
    car = with_dampers(preset("full_car_roll_his"), 1000.0)
    loads = body_loads(car)
    return car, loads, car_lti(car, loads=loads)


F_LTI = np.linspace(0.0, 5.0, 26)


def _lti_vs_exact(car, loads, sys):
    sub = sys[["theta", "load_transfer_front"], ["a_y"]]
    s = 2j * np.pi * F_LTI
    lti = np.array([np.asarray(sub(x)).reshape(-1) for x in s])
    r = loaded_response(car, loads, s)
    front = loads.axle_names.index("front")
    exact = np.column_stack([r["dofs"][:, car.dofs.index("theta"), 0],
                             r["load_transfer"][:, front, 0]])
    dc = np.asarray(control.dcgain(sub), dtype=float).reshape(-1)
    return lti, exact, dc


def test_lti_equals_exact_conventional(conventional_damped):
    lti, exact, dc = _lti_vs_exact(*conventional_damped)
    # Tolerance 1e-9: for a conventional car the LTI holds the same matrices.
    assert np.max(np.abs(lti - exact) / np.max(np.abs(exact), axis=0)) < 1e-9
    assert dc == pytest.approx(exact[0].real, rel=1e-9)
    # and its DC equals my compliant-tyre series model
    theta, axles = series_roll(conventional_damped[0])
    assert dc[0] == pytest.approx(theta, rel=1e-9)
    assert dc[1] == pytest.approx(axles[0][2] / axles[0][0], rel=1e-9)


def test_lti_equals_exact_his(his_damped):
    lti, exact, dc = _lti_vs_exact(*his_damped)
    # Tolerance 1e-3 of each output's largest value: the HIS pipes are a
    # rational approximation, sized for 1 % / 1 deg over 0-20 Hz; measured
    # ~1e-4 over 0-5 Hz.  At DC the fluid network is statically exact (a
    # compliance and a closed volume), so 1e-6 there.
    assert np.max(np.abs(lti - exact) / np.max(np.abs(exact), axis=0)) < 1e-3
    assert dc == pytest.approx(exact[0].real, rel=1e-6)


# --- 6. step and ramp settle to the static roll -------------------------------------


@pytest.mark.parametrize("kind", ["step", "ramp"])
@pytest.mark.parametrize("which", ["conventional", "his"])
def test_step_and_ramp_settle_to_static_roll(kind, which, conventional_damped, his_damped):
    car, _, sys = conventional_damped if which == "conventional" else his_damped
    res = roll_response(car, kind, ay_g=0.5, duration_s=4.0, sys=sys)
    # the static angle itself, checked against the closed form where I have one
    if which == "conventional":
        assert res.steady_deg == pytest.approx(0.5 * series_roll(car)[0] * DEG * G, rel=1e-9)
    # Tolerance 0.5 % (the brief): the slowest mode a_y excites, body roll on
    # the compliant tyres (LTI eigenvalue -2.73 +- 10.9j: 1.8 Hz, zeta 0.24,
    # for the conventional car with 2500 N s/m), decays like exp(-2.73 t),
    # ~2e-5 by t = 4 s (measured 1.7e-5).
    assert res.theta_deg[-1] == pytest.approx(res.steady_deg, rel=5e-3)
    assert res.steady_deg > 0                               # leans out of a left turn
    # causality: a_y is a force on the body, the angle starts at zero
    assert res.theta_deg[0] == 0.0
    if kind == "step":
        # a damped second-order system overshoots by less than 100 %
        assert 0.0 < res.overshoot < 1.0


# --- 7. yaw: the bicycle model --------------------------------------------------------


def yaw_car(mu=(50.0, 40.0), iz=2100.0):
    # m_u,f x_f = -m_u,r x_r (50 * 1.2 = 40 * 1.5): the whole car's mass
    # centre O is at the body's CG, so I_z needs no parallel-axis shift here.
    return full_car(xf=1.2, xr=-1.5, mu=mu, hrc=(0.55, 0.55), h=0.55, cy=(6e4, 7.5e4),
                    eps=(0.0, 0.0), cs=(2000.0, 2000.0), ct=100.0, iz=iz, name="yaw")


def bicycle(car, speed, iz_about_o):
    """Closed forms and the hand-built 2-state model (module docstring)."""
    groups = _axle_groups(car)
    ms = car.body.mass
    muf = sum(c.unsprung_mass for c in groups[0])
    mur = sum(c.unsprung_mass for c in groups[1])
    xf, xr = groups[0][0].x, groups[1][0].x
    m = ms + muf + mur
    xg = (muf * xf + mur * xr) / m
    a, b = xf - xg, xg - xr
    L = a + b
    cf = sum(c.cornering_stiffness for c in groups[0])
    cr = sum(c.cornering_stiffness for c in groups[1])
    mf = ms * (-xr) / L + muf                              # static axle masses
    mr = ms * xf / L + mur
    assert mf == pytest.approx(m * b / L, rel=1e-12)
    K = mf / cf - mr / cr                                  # rad / (m/s^2)
    V = speed
    A = np.array([[-(cf + cr) / (m * V), -V - (a * cf - b * cr) / (m * V)],
                  [-(a * cf - b * cr) / (iz_about_o * V), -(a * a * cf + b * b * cr) / (iz_about_o * V)]])
    B = np.array([cf / m, a * cf / iz_about_o])
    return dict(K=K, L=L, m=m, xg=xg, mr=mr, cr=cr, b=b, A=A, B=B,
                gain=V / (L + K * V ** 2))


@pytest.fixture(scope="module")
def yaw_case():
    car = yaw_car()
    assert abs(roll_axis(car)[1]) < 1e-12                  # h_r = 0: roll switched off
    return car, step_steer(car, 25.0, 0.4)


def test_step_steer_steady_state_is_the_bicycle_model(yaw_case):
    car, res = yaw_case
    V, ay = 25.0, 0.4 * G
    bi = bicycle(car, V, car.body.yaw_inertia)
    r_ss = ay / V
    delta = bi["L"] * r_ss / V + bi["K"] * ay
    # Tolerances 1e-9: closed forms of the same linear steady state.
    assert res.understeer_deg_per_g == pytest.approx(bi["K"] * DEG * G, rel=1e-9)
    assert res.understeer_deg_per_g == pytest.approx(understeer_gradient(car, 0.4), rel=1e-9)
    assert res.steer_deg == pytest.approx(delta * DEG, rel=1e-9)
    assert r_ss / delta == pytest.approx(bi["gain"], rel=1e-9)
    beta = r_ss * (bi["b"] / V - bi["mr"] * V / bi["cr"])
    assert res.sideslip_deg == pytest.approx(beta * DEG, rel=1e-9)
    # the hand-built model's DC agrees with the closed forms
    x0 = np.linalg.solve(-bi["A"], bi["B"])
    assert x0[1] == pytest.approx(bi["gain"], rel=1e-12)
    assert x0[0] / V == pytest.approx(beta / delta, rel=1e-12)
    # numbers of the report
    assert bi["K"] * DEG * G == pytest.approx(1.2923, abs=1e-4)
    # time series: settles to the steady yaw rate and a_y (0.5 %: yaw modes
    # of a 25 m/s car decay in well under a second, the record is 4 s)
    assert res.yaw_rate_deg_s[-1] == pytest.approx(r_ss * DEG, rel=5e-3)
    assert res.ay_out_g[-1] == pytest.approx(0.4, rel=5e-3)


def test_step_steer_yaw_rate_frf_at_1hz_is_the_bicycle_model(yaw_case):
    car, res = yaw_case
    bi = bicycle(car, 25.0, car.body.yaw_inertia)
    w = 2 * np.pi * 1.0
    g1 = np.linalg.solve(1j * w * np.eye(2) - bi["A"], bi["B"])[1]
    # Tolerance 1e-9: h_r = 0 decouples the roll exactly; same 2-state model.
    assert res.yaw_gain_1hz == pytest.approx(abs(g1), rel=1e-9)
    assert res.yaw_gain_ratio_1hz == pytest.approx(abs(g1) / bi["gain"], rel=1e-9)
    assert res.yaw_phase_lag_1hz_deg == pytest.approx(-np.angle(g1, deg=True), rel=1e-9)


def test_yaw_inertia_is_shifted_to_the_mass_centre():
    car = yaw_car(mu=(70.0, 30.0))              # x_G = (140 * 1.2 - 60 * 1.5) / 1400 = 0.0557 m
    res = step_steer(car, 25.0, 0.4)
    bi = bicycle(car, 25.0, 1.0)
    iz_o = car.body.yaw_inertia - bi["m"] * bi["xg"] ** 2
    bi = bicycle(car, 25.0, iz_o)
    g1 = np.linalg.solve(2j * np.pi * np.eye(2) - bi["A"], bi["B"])[1]
    # steady state is independent of I_z (passes either way) ...
    assert res.understeer_deg_per_g == pytest.approx(bi["K"] * DEG * G, rel=1e-9)
    # ... the 1 Hz gain is not: 1e-9, the same linear model
    assert res.yaw_gain_1hz == pytest.approx(abs(g1), rel=1e-9)


# --- 8. anti-roll bar split, load sensitivity and understeer ------------------------


def _bar_split(car, front_fraction, eps=None):
    total = sum(b.stiffness for b in car.anti_roll_bars)
    corners = car.corners if eps is None else tuple(
        dataclasses.replace(c, load_sensitivity=eps) for c in car.corners)
    return dataclasses.replace(car, corners=corners, anti_roll_bars=(
        AntiRollBar(("fl", "fr"), front_fraction * total),
        AntiRollBar(("rl", "rr"), (1 - front_fraction) * total)))


SPLITS = (0.2, 0.5, 0.8)


def _own_understeer(car, tab, ay_g):
    """K [deg/g] from C_axle = 2 C_0 (1 - eps Delta^2 / F_0) (module docstring)."""
    ms = car.body.mass
    groups = _axle_groups(car)
    xf, xr = groups[0][0].x, groups[1][0].x
    L = xf - xr
    masses = (ms * (-xr) / L + sum(c.unsprung_mass for c in groups[0]),
              ms * xf / L + sum(c.unsprung_mass for c in groups[1]))
    caxle = []
    for group, mass, name in zip(groups, masses, ("front", "rear")):
        f0 = mass * G / 2                                  # symmetric car: half per wheel
        delta = tab.load_transfer_per_g[name] * ay_g
        caxle.append(sum(c.cornering_stiffness * (1 - c.load_sensitivity * delta ** 2 / f0)
                         for c in group))
    return (masses[0] / caxle[0] - masses[1] / caxle[1]) * DEG * G


def test_moving_bar_stiffness_forward_raises_share_and_understeer():
    base = preset("full_car_conventional")
    assert all(c.load_sensitivity > 0 for c in base.corners)
    shares, ks = [], []
    for fr in SPLITS:
        car = _bar_split(base, fr)
        tab = handling_table(car)
        k = understeer_gradient(car, ay_g=0.4)
        # Tolerance 1e-9: my secant-stiffness closed form of the same steady state.
        assert k == pytest.approx(_own_understeer(car, tab, 0.4), rel=1e-9)
        shares.append(tab.front_load_transfer_share)
        ks.append(k)
    assert np.all(np.diff(shares) > 0)
    assert np.all(np.diff(ks) > 0)
    # the effect is not marginal (~0.1 deg/g from 20 % to 80 % front)
    assert ks[-1] - ks[0] > 0.05


def test_bar_split_does_not_change_understeer_without_load_sensitivity():
    base = preset("full_car_conventional")
    ks = [understeer_gradient(_bar_split(base, fr, eps=0.0), ay_g=0.4) for fr in SPLITS]
    shares = [handling_table(_bar_split(base, fr, eps=0.0)).front_load_transfer_share
              for fr in SPLITS]
    assert np.all(np.diff(shares) > 0)                     # the transfer does move ...
    # ... but the axle sums stay 2 C_0: K is m_f / C_f - m_r / C_r of the
    # static masses.  Tolerance 1e-12: rounding only.
    groups = _axle_groups(base)
    L = groups[0][0].x - groups[1][0].x
    mf = base.body.mass * (-groups[1][0].x) / L + sum(c.unsprung_mass for c in groups[0])
    mr = base.body.mass * groups[0][0].x / L + sum(c.unsprung_mass for c in groups[1])
    k0 = (mf / 1.2e5 - mr / 1.2e5) * DEG * G
    assert ks == pytest.approx([k0] * 3, rel=1e-12)
