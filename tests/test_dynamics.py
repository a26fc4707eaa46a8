"""The dynamics layer: simulator against closed forms worked out by hand,
event location on the domain boundary, the rigorous re-check of a
violation, and the replay classification (weak proof / genuine).

Every expected value below is derived independently of drillsmt: by hand
(written out in the comments), with sympy, with Fractions or with mpmath at
high precision. Nothing is copied from the tool's output.
"""

from __future__ import annotations

import math
from fractions import Fraction as F

import mpmath
import numpy as np
import pytest
import sympy

from conftest import ENCODINGS, problem
from drillsmt.checker import check_file, check_text, read_text
from drillsmt.dynamics import arith, closedform, flows, replay
from drillsmt.dynamics.simulate import (DOMAIN_TOL, Decisions, Given, Point, Policy,
                                        Simulator, Trace, simulate)
from drillsmt.frontend.elaborate import elaborate
from drillsmt.frontend.parser import parse_archive, parse_formula, parse_program
from drillsmt.verdict import Verdict

FLAWED = ENCODINGS / "flawed"
T = sympy.Symbol(closedform.TIME_NAME, real=True)     # the closed forms' time, in sympy


def _model(path):
    text = read_text(str(path))
    return elaborate(parse_archive(text, str(path)).entries[0], str(path), text)


def _text_model(text):
    return elaborate(parse_archive(text, "<test>").entries[0], "<test>", text)


def _sym(name):
    return sympy.Symbol(name, real=True)


def _rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


# ================================================================ closed forms
# w' = (u - f - c*w)/Jr, pos' = a1*wob + a2*w with concrete rationals.
EXP = dict(u=F(3), f=F(1), c=F(1, 2), Jr=F(2), a1=F(1, 3), a2=F(2, 5), wob=F(3))
EXP_START = dict(w=F(7, 3), pos=F(1, 7))
EXP_ODE = "{w' = (u - f - c*w)/Jr, pos' = a1*wob + a2*w}"


def _exp_by_hand(t, w0=EXP_START["w"], pos0=EXP_START["pos"], p=EXP):
    """By hand: with W = (u-f)/c and k = c/Jr,
        w(t)   = W + (w0 - W) e^(-k t)
        pos(t) = pos0 + a1*wob*t + a2*(W*t + (w0 - W)*(1 - e^(-k t))/k)
    (the integral of w from 0 to t). Evaluated in mpmath at 50 digits."""
    with mpmath.workdps(50):
        q = {k: mpmath.mpf(v.numerator) / v.denominator for k, v in p.items()}
        w0 = mpmath.mpf(w0.numerator) / w0.denominator
        pos0 = mpmath.mpf(pos0.numerator) / pos0.denominator
        W = (q["u"] - q["f"]) / q["c"]
        k = q["c"] / q["Jr"]
        t = mpmath.mpf(t)
        e = mpmath.exp(-k * t)
        w = W + (w0 - W) * e
        pos = pos0 + q["a1"] * q["wob"] * t + q["a2"] * (W * t + (w0 - W) * (1 - e) / k)
        return w, pos


def test_exponential_closed_form_matches_the_analytic_solution():
    ode = parse_program(EXP_ODE)
    cf = flows.closed_form(ode, EXP)
    assert cf is not None and cf.kind == "exponential"
    # symbolically: the closed form is the hand solution, with symbolic w0, pos0
    W = sympy.Rational(2) / sympy.Rational(1, 2)          # (u - f)/c = 4
    k = sympy.Rational(1, 2) / 2                           # c/Jr = 1/4
    w0, p0 = _sym("w"), _sym("pos")
    hand = {"w": W + (w0 - W) * sympy.exp(-k * T),
            "pos": p0 + sympy.Rational(1, 3) * 3 * T
            + sympy.Rational(2, 5) * (W * T + (w0 - W) * (1 - sympy.exp(-k * T)) / k)}
    exprs = {x: arith.to_sympy(e) for x, e in cf.exprs}       # IR terms
    for x in ("w", "pos"):
        assert sympy.simplify(exprs[x] - hand[x]) == 0, (x, exprs[x])
    # numerically, at several times, to 1e-12 relative
    ts = np.array([0.0, 0.1, 0.5, 1.0, 2.5, 7.0, 20.0])
    got = cf.at(ts, {x: float(v) for x, v in EXP_START.items()})
    for i, t in enumerate(ts):
        w, pos = _exp_by_hand(t)
        assert _rel(got["w"][i], float(w)) < 1e-12
        assert _rel(got["pos"][i], float(pos)) < 1e-12


def test_exponential_flow_in_the_simulator_and_rigorously():
    ode = parse_program(EXP_ODE)
    env = dict(EXP, **EXP_START)
    tr = Simulator(Given([("ode", 1.5)])).run(ode, env)
    assert tr.status == "completed"
    [rec] = tr.flows
    assert rec.kind == "exponential" and rec.stop == "duration"
    assert rec.duration == 1.5
    w, pos = _exp_by_hand(1.5)
    assert _rel(tr.final["w"], float(w)) < 1e-12
    assert _rel(tr.final["pos"], float(pos)) < 1e-12
    # the rigorous evaluation of the closed form encloses the true value
    cf = flows.closed_form(ode, EXP)
    at = dict(EXP_START, **{T.name: F(3, 2)})
    for x, e in cf.exprs:
        enc = arith.rterm(e, at)
        true = {"w": w, "pos": pos}[x]
        assert isinstance(enc, arith.Interval)
        assert enc.a <= true <= enc.b
        assert enc.b - enc.a < 1e-25


def test_polynomial_closed_form_is_exact():
    ode = parse_program("{x' = v, v' = a}")
    cf = flows.closed_form(ode, {"a": F(-3, 7)})
    assert cf is not None and cf.kind == "polynomial"
    exprs = {x: arith.to_sympy(e) for x, e in cf.exprs}
    x0, v0 = _sym("x"), _sym("v")
    a = sympy.Rational(-3, 7)
    assert sympy.expand(exprs["x"] - (x0 + v0 * T + a * T**2 / 2)) == 0
    assert sympy.expand(exprs["v"] - (v0 + a * T)) == 0
    # evaluated rigorously at rational times it stays an exact Fraction
    for t in (F(0), F(1, 3), F(5, 2), F(10)):
        at = {"x": F(2, 9), "v": F(5, 4), T.name: t}
        got = arith.rterm(dict(cf.exprs)["x"], at)
        assert isinstance(got, F)
        assert got == F(2, 9) + F(5, 4) * t + F(-3, 7) * t * t / 2


def test_nonlinear_flow_has_no_closed_form_and_is_integrated_numerically():
    ode = parse_program("{x' = x^2}")
    assert flows.closed_form(ode, {}) is None
    x0 = F(1, 2)
    tr = Simulator(Given([("ode", 1.0)])).run(ode, {"x": x0})      # blows up at t = 2
    assert tr.status == "completed"
    [rec] = tr.flows
    assert rec.kind == "numeric" and rec.duration == 1.0
    # x(t) = 1/(1/x0 - t); check every recorded point of the flow
    pts = [p for p in tr.points if p.flow == 0]
    assert len(pts) > 10
    for p in pts:
        exact = 1.0 / (1.0 / float(x0) - p.time)
        assert _rel(float(p.env()["x"]), exact) < 1e-6, p.time
    assert _rel(tr.final["x"], 1.0) < 1e-6


def test_numeric_flows_are_refused_when_numeric_is_off():
    ode = parse_program("{x' = x^2}")
    with pytest.raises(arith.NotSimulable):
        Simulator(Given([("ode", 1.0)]), numeric=False).run(ode, {"x": F(1, 2)})


def test_division_by_zero_on_the_right_hand_side_has_no_run():
    ode = parse_program("{x' = 1/y}")
    tr = Simulator(Given([("ode", 1.0)])).run(ode, {"x": F(1), "y": F(0)})
    assert tr.status == "blocked" and not tr.flows
    assert flows.closed_form(ode, {"y": F(0)}) is None
    # the same ODE with y = 2 runs: x(1) = 1 + 1/2
    tr = Simulator(Given([("ode", 1.0)])).run(ode, {"x": F(1), "y": F(2)})
    assert tr.status == "completed" and abs(tr.final["x"] - 1.5) < 1e-12
    # a divisor that changes along the flow is refused (y/y must not become 1)
    ode = parse_program("{x' = y/y, y' = -1}")
    tr = Simulator(Given([("ode", 2.0)])).run(ode, {"x": F(0), "y": F(1)})
    assert tr.status == "blocked"


# ============================================================ event location
def test_domain_end_of_a_polynomial_flow():
    # x(t) = 1 - t leaves x >= 0 at t = 1
    ode = parse_program("{x' = -1 & x >= 0}")
    tr = Simulator(Decisions()).run(ode, {"x": F(1)})
    [rec] = tr.flows
    assert rec.stop == "domain" and rec.kind == "polynomial"
    assert abs(rec.duration - 1.0) < 1e-8
    assert abs(tr.final["x"]) < 1e-8
    assert abs(tr.points[-1].time - 1.0) < 1e-8


def test_domain_end_of_an_exponential_flow():
    # w(t) = 2 e^(-t) = 1/2 at t = ln 4
    ode = parse_program("{w' = -w & w >= 1/2}")
    tr = Simulator(Decisions()).run(ode, {"w": F(2)})
    [rec] = tr.flows
    assert rec.stop == "domain" and rec.kind == "exponential"
    assert abs(rec.duration - math.log(4)) < 1e-8
    assert abs(tr.final["w"] - 0.5) < 1e-8


def test_a_given_duration_beyond_the_domain_stops_at_the_domain():
    # x(t) = 1 - t: asked for 3 time units, the domain x >= 0 ends at 1
    ode = parse_program("{x' = -1 & x >= 0}")
    tr = Simulator(Given([("ode", 3.0)])).run(ode, {"x": F(1)})
    [rec] = tr.flows
    assert rec.stop == "domain" and abs(rec.duration - 1.0) < 1e-8
    # and a duration inside the domain is kept
    tr = Simulator(Given([("ode", 0.25)])).run(ode, {"x": F(1)})
    assert tr.flows[0].stop == "duration" and abs(tr.final["x"] - 0.75) < 1e-12


# A narrow excursion out of the domain, between two samples: with
# x(t) = h - (t - t0)^2, i.e. x0 = h - t0^2, v0 = 2*t0, x'' = -2, the domain
# x <= 0 is left at t0 - sqrt(h) and re-entered at t0 + sqrt(h). With
# h = 1e-6 (window 0.002 wide) and t0 = 1/2 + 1/800 (midway between the
# samples k/400 of a flow of length 1), no sample k/400 falls in the window.
H = F(1, 10**6)
T0 = F(1, 2) + F(1, 800)
EXCURSION = "{x' = v, v' = -2 & x <= 0}"
EXCURSION_START = {"x": H - T0**2, "v": 2 * T0}


def test_excursion_window_falls_between_samples():
    # the premise of the next test, checked exactly: x(k/400) <= 0 for every k
    x0, v0 = EXCURSION_START["x"], EXCURSION_START["v"]
    assert all(x0 + v0 * F(k, 400) - F(k, 400) ** 2 <= 0 for k in range(401))
    assert x0 + v0 * T0 - T0**2 == H > 0


def test_a_narrow_excursion_between_samples_ends_the_flow():
    ode = parse_program(EXCURSION)
    tr = Simulator(Given([("ode", 1.0)])).run(ode, dict(EXCURSION_START))
    [rec] = tr.flows
    exit_time = float(T0) - math.sqrt(float(H))          # 0.50025
    assert rec.stop == "domain", f"the flow ran {rec.duration} through its domain's exit " \
                                 f"at {exit_time}"
    assert abs(rec.duration - exit_time) < 1e-8


def test_rigorous_recheck_does_not_trust_a_run_through_a_missed_excursion():
    """Whatever the sampling, a run past the excursion is no run: the
    re-check decides the domain on the whole flow (Z3 for a polynomial flow)."""
    ode = parse_program(EXCURSION)
    env = dict(EXCURSION_START)
    # a run that flows for 1 time unit, as a sampling simulator might claim
    x1 = H - (1 - T0) ** 2
    v1 = EXCURSION_START["v"] - 2
    pts = (Point(0.0, tuple(sorted(env.items())), "initial state", True),
           Point(0.0, tuple(sorted(env.items())), "flow", True, 1, 0),
           Point(1.0, (("v", float(v1)), ("x", float(x1))), "flow", True, 1, 0))
    claimed = Trace(pts, (("ode", 1.0),), (), "completed", 1)
    # x(1) = h - (1 - t0)^2 < -1/10, so 'x >= -1/10' is false at t = 1
    assert x1 < F(-1, 10)
    ok, why, _ = replay.confirm_point(ode, env, claimed, 2, parse_formula("x >= -1/10"))
    assert ok is False
    assert "domain" in why


def test_a_flow_that_leaves_its_domain_at_once_has_duration_zero():
    """p' = 1 from p = 1/2 with domain p <= 1/2: the start is on the
    boundary (inside), and every t > 0 is outside, so the flow stops at once
    and no recorded point lies outside the domain."""
    ode = parse_program("{p' = 1 & p <= 1/2}")
    tr = Simulator(Given([("ode", 1.0)])).run(ode, {"p": F(1, 2)})
    [rec] = tr.flows
    assert rec.duration < 1e-6 and rec.stop == "domain", (rec.duration, rec.stop)
    assert all(arith.fformula(ode.domain, p.env(), DOMAIN_TOL)
               for p in tr.points if p.flow == 0)


def test_a_start_outside_the_domain_beyond_rounding_has_no_run():
    """p = 1/2 + 1e-6 is outside p <= 1/2 by far more than rounding: the
    ODE cannot start (a run starts inside its domain), so the program is
    blocked rather than run for its duration."""
    ode = parse_program("{p' = -1 & p <= 1/2}")
    tr = Simulator(Given([("ode", 1.0)])).run(ode, {"p": F(1, 2) + F(1, 10**6)})
    assert tr.status == "blocked" and not tr.flows


def test_a_flow_resting_on_its_domain_boundary_runs_for_its_duration():
    """x' = 3*(1/10 - x) from x = 1/10 is at rest: x(t) = 1/10 for all t,
    so the domain x - 1/10 >= 0 holds (with equality) on the whole flow. The
    drill models do this on the stopping surface (coasting keeps
    M = pos + a2*Jr*w/c = d exactly)."""
    ode = parse_program("{x' = 3*(1/10 - x) & x - 1/10 >= 0}")
    tr = Simulator(Given([("ode", 1.0)])).run(ode, {"x": F(1, 10)})
    [rec] = tr.flows
    assert abs(rec.duration - 1.0) < 1e-9, (rec.duration, rec.stop)


# ============================================================ exact re-check
def _flow_to(ode_text, env, duration):
    ode = parse_program(ode_text)
    tr = Simulator(Given([("ode", duration)])).run(ode, dict(env))
    assert tr.status == "completed" and tr.points[-1].flow == 0
    return ode, tr


def test_recheck_confirms_a_clear_polynomial_violation_exactly():
    # x(1) = 0 + 1 + 1/2 = 3/2 > 1
    env = {"x": F(0), "v": F(1), "a": F(1)}
    ode, tr = _flow_to("{x' = v, v' = a}", env, 1.0)
    ok, why, final = replay.confirm_point(ode, env, tr, len(tr.points) - 1,
                                          parse_formula("x <= 1"))
    assert ok is True and "exact rational" in why
    assert dict(final)["x"] == "3/2" and dict(final)["v"] == "2"


def test_recheck_refuses_a_violation_that_only_floats_see():
    # exactly x(1) = 1/10 + 2/10 = 3/10, so x <= 3/10 holds; in floats
    # 0.1 + 0.2 = 0.30000000000000004 > 0.3 (an excess of 5.6e-17)
    assert 0.1 + 0.2 * 1.0 > 0.3
    env = {"x": F(1, 10), "v": F(2, 10), "a": F(0)}
    ode, tr = _flow_to("{x' = v, v' = a}", env, 1.0)
    f = parse_formula("x <= 3/10")
    assert not arith.fformula(f, {k: float(v) for k, v in tr.final.items()})   # float: violated
    ok, why, _ = replay.confirm_point(ode, env, tr, len(tr.points) - 1, f)
    assert ok is False


def test_recheck_confirms_a_violation_that_floats_miss():
    # exactly 3/10 < 3/10 + 10^-17, so x >= 3/10 + 10^-17 is false; in floats
    # 3/10 + 1e-17 rounds to 0.3 < 0.30000000000000004: the float run sees no violation
    env = {"x": F(1, 10), "v": F(2, 10), "a": F(0)}
    ode, tr = _flow_to("{x' = v, v' = a}", env, 1.0)
    f = parse_formula("x >= 3/10 + 1/10^17")
    assert arith.fformula(f, {k: float(v) for k, v in tr.final.items()})       # float: holds
    ok, why, final = replay.confirm_point(ode, env, tr, len(tr.points) - 1, f)
    assert ok is True and dict(final)["x"] == "3/10"


def test_recheck_of_an_exponential_flow_confirms_a_clear_violation_by_intervals():
    # w(1) = e^-1 = 0.3679 < 1/2, pos(1) = 1 - e^-1
    env = {"pos": F(0), "w": F(1)}
    ode, tr = _flow_to("{pos' = w, w' = -w}", env, 1.0)
    ok, why, final = replay.confirm_point(ode, env, tr, len(tr.points) - 1,
                                          parse_formula("w >= 1/2"))
    assert ok is True and "interval" in why
    # the reported enclosure contains e^-1 (mpmath, independently)
    lo, hi = (mpmath.mpf(s) for s in dict(final)["w"].strip("[]").split(","))
    with mpmath.workdps(40):
        assert lo - mpmath.mpf(10)**-15 <= mpmath.exp(-1) <= hi + mpmath.mpf(10)**-15


@pytest.mark.parametrize("f", ["pos + w <= 1", "pos + w < 1", "pos + w >= 1"])
def test_recheck_of_an_exponential_flow_does_not_decide_the_boundary(f):
    # pos + w = 1 exactly along the flow (pos' + w' = 0): on the boundary of
    # each formula; "< 1" is even false there, but no enclosure of the
    # transcendental values can show it, so nothing may be confirmed
    env = {"pos": F(0), "w": F(1)}
    ode, tr = _flow_to("{pos' = w, w' = -w}", env, 1.0)
    ok, why, _ = replay.confirm_point(ode, env, tr, len(tr.points) - 1, parse_formula(f))
    assert ok is False


def test_recheck_follows_the_discrete_steps_exactly():
    prog = parse_program("x := x + 1/3; { x := 2*x; ++ x := 0; }; ?(x > 0); y := x - 1;")
    env = {"x": F(1, 3), "y": F(0)}
    tr = Simulator(Decisions()).run(prog, dict(env))
    assert tr.final["y"] == F(1, 3) and isinstance(tr.final["y"], F)
    ok, why, final = replay.confirm_point(prog, env, tr, len(tr.points) - 1,
                                          parse_formula("y < 1/3"))
    assert ok is True and dict(final)["y"] == "1/3"
    ok, _, _ = replay.confirm_point(prog, env, tr, len(tr.points) - 1,
                                    parse_formula("y <= 1/3"))
    assert ok is False


# ============================================================ classification
@pytest.mark.slow
def test_coasting_cut_removed_is_a_weak_proof():
    """encodings/flawed/4-without-coasting-cut.kyx: its header says the
    hybrid program is model 4's character for character (only a proof hint
    was removed), and model 4 is proved (tests/test_models.py), so every
    run is safe: any failure is the proof's, never a real crossing."""
    # the proof as written: synthesis finds the missing cut and proves it
    [r] = check_file(str(FLAWED / "4-without-coasting-cut.kyx"), synthesis=False)
    assert r.verdict == Verdict.UNPROVED, r.message
    cx = r.counterexample
    assert cx is not None and not cx.genuine
    assert cx.classification == "weak proof", cx.replay_explanation
    assert isinstance(cx.run, Trace) and cx.run.points
    # the replayed run keeps the true invariant M = pos + a2*Jr*w/c <= d
    for p in cx.run.points:
        e = {k: float(v) for k, v in p.state}
        m = e["pos"] + e["a2"] * e["Jr"] * e["w"] / e["c"]
        assert m <= e["d"] + 1e-9 * (abs(e["d"]) + abs(m)), p


def _brake_half_b():
    [r] = check_file(str(FLAWED / "1-brake-half-B.kyx"))
    return r


def test_brake_half_b_is_a_genuine_counterexample_rechecked_by_hand():
    r = _brake_half_b()
    assert r.verdict == Verdict.REFUTED, r.message
    cx = r.counterexample
    assert cx.genuine and cx.classification == "genuine counterexample"
    tr = cx.run
    assert isinstance(tr, Trace) and tr.status == "completed"
    # some recorded point is past the nerve
    assert any(float(p.env()["pos"]) > float(p.env()["d"]) for p in tr.points)
    # independent re-check, in Fractions, of the run from its initial state
    s = tr.points[0].env()
    B, d, m, fk, fs = (F(s[k]) for k in ("B", "d", "m", "fk", "fs"))
    pos0, vel0 = F(s["pos"]), F(s["vel"])
    # the Problem's assumptions, exactly
    assert B > 0 and m > 0 and fk > 0 and fs >= fk and vel0 >= 0
    assert vel0**2 / (2 * B) <= d - pos0
    # the run brakes (ctrl choice 2: acc := -B/2) and takes the boundary ODE (plant 2)
    assert [d_ for d_ in tr.decisions if d_[0] == "choice"] == [("choice", 2), ("choice", 2)]
    acc = -B / 2
    t = _sym("t")
    pos_t = pos0 + vel0 * t + sympy.Rational(acc.numerator, acc.denominator) * t**2 / 2
    vel_t = vel0 + sympy.Rational(acc.numerator, acc.denominator) * t
    Bs, ds = sympy.Rational(B.numerator, B.denominator), sympy.Rational(d.numerator, d.denominator)
    g = vel_t**2 / (2 * Bs) - (ds - pos_t)            # boundary domain: g >= 0
    tau = sympy.Rational(2) * sympy.Rational(vel0.numerator, vel0.denominator) / Bs  # vel = 0
    assert vel0 > 0
    # domain on [0, tau]: vel decreases linearly to 0; g(0) >= 0 and
    # g' = vel*(1 + acc/B) = vel/2 >= 0 there
    assert g.subs(t, 0) >= 0
    assert sympy.expand(sympy.diff(g, t) - vel_t / 2) == 0
    assert vel_t.subs(t, tau) == 0
    # the drill comes to rest past the nerve: pos(tau) = pos0 + vel0^2/B > d
    assert pos_t.subs(t, tau) == sympy.Rational(pos0.numerator, pos0.denominator) \
        + sympy.Rational(vel0.numerator, vel0.denominator) ** 2 / Bs
    assert pos_t.subs(t, tau) > ds
    # and the simulated run is that run
    [flow] = tr.flows
    assert abs(flow.duration - float(tau)) < 1e-8
    assert abs(float(tr.final["pos"]) - float(pos_t.subs(t, tau))) < 1e-8


def test_refuted_counterexample_state_is_the_runs_initial_state():
    """README: ``initial`` names the symbols as written in the model, for a
    confirmed run its initial state. Those values must be where the
    confirmed run starts, or the reported counterexample is not a
    counterexample."""
    r = _brake_half_b()
    cx = r.counterexample
    state = {n: v.rational for n, v in cx.state}
    start = cx.run.points[0].env()
    wrong = {n: (str(state[n]), str(start[n])) for n in cx.initial
             if n in start and state[n] != F(start[n])}
    assert not wrong, f"reported initial value vs. the run's start: {wrong}"


# tiny Problems through check_text and the public replay API
RISE = "x = 0 & v = 1 -> [{{x' = v, v' = -1 & v >= 0}}@invariant(v <= 1)] {goal}"
# x(t) = t - t^2/2 while v = 1 - t >= 0 (t <= 1): x rises to its maximum 1/2 at t = 1.
# The cut v <= 1 says nothing about x, so dW fails and dI (x' = v <= 0) fails too.


def _invalid(r):
    return [o for o in r.obligations if o.status == "invalid"]


def test_tiny_genuine_case_is_refuted_and_replays_as_genuine():
    text = problem("Real x; Real v;", RISE.format(goal="x <= 1/4"))
    [r] = check_text(text, "<test>", 5.0, synthesis=False)   # the proof as written
    assert r.verdict == Verdict.REFUTED, r.message
    assert r.counterexample.classification == "genuine counterexample"
    # by hand: x(1/2) = 1/2 - 1/8 = 3/8 > 1/4
    assert F(1, 2) - F(1, 8) > F(1, 4)
    m = _text_model(text)
    obs = _invalid(r)
    assert obs
    for o in obs:
        rep = replay.replay(o.obligation, o.model, m.constants)
        assert rep.classification == replay.GENUINE and rep.confirmed, rep.explanation
        assert rep.violated == "x <= 1/4"
        # the violating state lies on x = t - t^2/2, v = 1 - t (from x = 0, v = 1)
        fin = dict(rep.final)
        xv, vv = F(fin["x"]), F(fin["v"])
        tt = 1 - vv
        assert xv == tt - tt * tt / 2 and xv > F(1, 4)


def test_tiny_weak_proof_replays_as_weak_proof():
    text = problem("Real x; Real v;", RISE.format(goal="x <= 1"))
    [r] = check_text(text, "<test>", 5.0, synthesis=False)   # the proof as written
    assert r.verdict == Verdict.UNPROVED, r.message       # true: max x = 1/2 <= 1
    m = _text_model(text)
    di = [o for o in _invalid(r) if o.obligation.rule == "dI"]
    assert di
    for o in di:
        rep = replay.replay(o.obligation, o.model, m.constants)
        assert rep.classification == replay.WEAK, rep.explanation
        assert not rep.confirmed
        xs = rep.trace.series("x")[1]
        assert xs.max() <= 1 and abs(xs.max() - 0.5) < 1e-6


def test_tiny_weak_proof_is_classified_weak_proof_by_the_checker():
    """The Problem has no loop, so its only runs start at x = 0, v = 1 and
    keep x <= 1/2: no failed obligation describes a real violation. A
    dW countermodel's state along the flow violates the goal by
    construction (it is the state where dW fails); re-running the branch
    from it finds that violation at t = 0, which is no step of any run."""
    text = problem("Real x; Real v;", RISE.format(goal="x <= 1"))
    [r] = check_text(text, "<test>", 5.0, synthesis=False)   # the proof as written
    assert r.counterexample is not None
    assert r.counterexample.classification == "weak proof", \
        r.counterexample.replay_explanation


# ============================================================ simulator basics
def test_assignments_are_exact():
    prog = parse_program("x := x + 1/3; y := 2*x - 1/7; x := x*y;")
    tr = Simulator(Decisions()).run(prog, {"x": F(1, 6), "y": F(0)})
    x1 = F(1, 6) + F(1, 3)
    y1 = 2 * x1 - F(1, 7)
    assert tr.final == {"x": x1 * y1, "y": y1}
    assert all(isinstance(v, F) for v in tr.final.values())
    assert tr.status == "completed"


def test_a_failing_test_blocks_the_run():
    prog = parse_program("x := x + 1; ?(x > 5); x := 100;")
    tr = Simulator(Decisions()).run(prog, {"x": F(1)})
    assert tr.status == "blocked"
    assert all(p.env()["x"] != 100 for p in tr.points)
    tr = Simulator(Decisions()).run(prog, {"x": F(5)})
    assert tr.status == "completed" and tr.final["x"] == 100


def test_choices_backtrack_past_failing_tests():
    # the first alternative passes its own test, but the test after the
    # choice fails for it: the executor must come back and take the second
    prog = parse_program("{ y := 1; ++ y := 2; ++ y := 3; }; ?(y >= 2);")
    tr = Simulator(Decisions()).run(prog, {"y": F(0)})
    assert tr.status == "completed" and tr.final["y"] == 2
    assert tr.decisions == (("choice", 2),)


def test_given_decisions_fix_the_choice():
    prog = parse_program("{ y := 1; ++ y := 2; ++ y := 3; }; ?(y >= 2);")
    tr = Simulator(Given([("choice", 3)])).run(prog, {"y": F(0)})
    assert tr.final["y"] == 3 and tr.decisions == (("choice", 3),)
    tr = Simulator(Given([("choice", 1)])).run(prog, {"y": F(0)})
    assert tr.status == "blocked"            # Given does not try another
    with pytest.raises(arith.NotSimulable):   # a decision of the wrong kind
        Simulator(Given([("ode", 1.0)])).run(prog, {"y": F(0)})


def test_nondeterministic_assignment_from_the_decision_source():
    prog = parse_program("x := *; ?(x > 0); y := x^2;")
    tr = Simulator(Given([("any", "x", F(7, 2))])).run(prog, {"x": F(0), "y": F(0)})
    assert tr.final == {"x": F(7, 2), "y": F(49, 4)}
    assert tr.decisions == (("any", "x", F(7, 2)),)
    # a Policy tries its input value first
    tr = Simulator(Policy(inputs={"x": F(3)})).run(prog, {"x": F(0), "y": F(0)})
    assert tr.final["y"] == 9
    # a proposed value that fails the test is backtracked over (0 first, then others)
    prog = parse_program("x := *; ?(x != 0 & x = 5);")
    tr = Simulator(Policy(inputs={"x": F(-1)})).run(prog, {"x": F(1)})
    assert tr.status == "blocked"           # none of -1, 0 and the random ones is 5
    tr = Simulator(Policy(inputs={"x": F(5)})).run(prog, {"x": F(1)})
    assert tr.status == "completed" and tr.final["x"] == 5


def test_loops_run_the_given_number_of_iterations():
    # top-level loop: iterations counted by run()
    prog = parse_program("{ x := x + 1; y := y + x; }*")
    tr = Simulator(Decisions()).run(prog, {"x": F(0), "y": F(0)}, iterations=5)
    assert tr.iterations == 5 and tr.status == "completed"
    assert tr.final == {"x": 5, "y": 1 + 2 + 3 + 4 + 5}
    # an inner loop repeats as often as the decision source says
    prog = parse_program("z := 0; { z := z + 2; }*")
    tr = Simulator(Policy(iterations=4)).run(prog, {"z": F(9)})
    assert tr.final["z"] == 8
    # a loop body that blocks in iteration 3 stops the run there
    prog = parse_program("{ x := x + 1; ?(x <= 2); }*")
    tr = Simulator(Decisions()).run(prog, {"x": F(0)}, iterations=5)
    assert tr.status == "blocked" and tr.iterations == 2 and tr.final["x"] == 2


def test_loop_with_flows_keeps_the_clock():
    # each iteration: v := v + 1, then x' = v for 1/2: x grows by v/2
    prog = parse_program("{ v := v + 1; {x' = v} }*")
    tr = Simulator(Policy(max_duration=0.5)).run(prog, {"x": F(0), "v": F(0)}, iterations=4)
    assert abs(tr.points[-1].time - 2.0) < 1e-12
    assert abs(tr.final["x"] - (1 + 2 + 3 + 4) / 2) < 1e-12
    assert [rec.iteration for rec in tr.flows] == [1, 2, 3, 4]


SEEDED = "{ { x := *; ?(x < -1); ++ x := 5; }; { y := y + x; ++ y := y - x; } }*"


def _seeded(seed):
    prog = parse_program(SEEDED)
    return Simulator(Policy(seed=seed, random_order=True)).run(prog, {"x": F(0), "y": F(0)},
                                                               iterations=8)


def test_seeded_policy_is_deterministic():
    a, b = _seeded(11), _seeded(11)
    assert a.decisions == b.decisions
    assert a.points == b.points
    assert a.final == b.final
    # the seed matters: some other seed gives other decisions
    assert any(_seeded(s).decisions != a.decisions for s in (1, 2, 3))


def test_seeded_model_simulation_is_deterministic():
    m = _model(ENCODINGS / "4-time-triggered.kyx")
    vals = dict(a1=F(1), a2=F(1), c=F(1), Jr=F(1), d=F(10), rob=F(1, 10), sfriction=F(1),
                kfriction=F(1, 2), T=F(1, 4), pos=F(0), w=F(1))

    def run():
        return simulate(m, dict(vals), Policy(seed=5, random_order=True, iterations=6),
                        iterations=6)
    a, b = run(), run()
    assert a.decisions == b.decisions and a.points == b.points
    assert a.iterations == 6


# The rigorous executor itself (strict decisions, durations, domains) is
# tested in tests/test_execute.py.


@pytest.mark.filterwarnings("ignore::RuntimeWarning")     # numpy's own overflow warnings
def test_plain_floats_are_computed_as_numpy_computes_them():
    """arith evaluates plain Python floats without numpy (a replay of one
    state): the same values as numpy's float64 for the operations and the
    edge cases numpy defines (x/0, 0/0, a negative base to a fractional
    power, overflow, nan in comparisons), and the same truth values."""
    import math
    vals = [0.0, -0.0, 1.0, -1.0, 2.5, -2.5, 0.5, 3.0, -3.0, 1e308, -1e308, 1e200,
            math.inf, -math.inf, math.nan]
    ops = {"x+y": np.add, "x-y": np.subtract, "x*y": np.multiply, "x/y": np.divide,
           "x^y": np.power}
    for text, ref in ops.items():
        t = parse_program(f"x := {text};").term
        for a in vals:
            for b in vals:
                got = arith.fterm(t, {"x": a, "y": b})
                with np.errstate(all="ignore"):
                    want = ref(np.float64(a), np.float64(b))
                assert type(got) is float and (got == want or (got != got and want != want)), \
                    (text, a, b, got, want)
    f = parse_formula("x <= y & !(x = y) | (x > 2*y -> x != y) | x >= y/3")
    for a in vals:
        for b in vals:
            for tol in (0.0, 1e-12, -1e-9):
                got = arith.fformula(f, {"x": a, "y": b}, tol)
                want = arith.fformula(f, {"x": np.float64(a), "y": np.float64(b)}, tol)
                assert type(got) is bool and got == bool(want), (a, b, tol)
