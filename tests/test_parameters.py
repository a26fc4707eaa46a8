"""encodings/parameters.toml: complete for the four models, plausible in SI
units as its comments document, an initial state of every Problem, and
safe and moving when the models are simulated with it."""

from __future__ import annotations

import math
import tomllib
from fractions import Fraction as F

import pytest

from conftest import ENCODINGS
from drillsmt.checker import read_text
from drillsmt.dynamics.simulate import Policy, problem_parts, simulate
from drillsmt.frontend import ir
from drillsmt.frontend.elaborate import elaborate
from drillsmt.frontend.parser import parse_archive
from drillsmt.logic import evaluate

PARAMS = ENCODINGS / "parameters.toml"
MODELS = {"1": "1-basic-motion.kyx", "2": "2-angular-motion.kyx", "3": "3-friction.kyx",
          "4": "4-time-triggered.kyx"}
SECTION = {"1": "basic", "2": "drill", "3": "drill", "4": "drill"}
RPM = 2 * math.pi / 60          # rad/s per rpm


@pytest.fixture(scope="module")
def params():
    with open(PARAMS, "rb") as fh:
        return tomllib.load(fh)


def _exact(x) -> F:
    """A TOML number as the exact rational it is written as (decimal)."""
    assert isinstance(x, (int, float)) and not isinstance(x, bool), x
    return F(repr(x)) if isinstance(x, float) else F(x)


def _model(key):
    path = ENCODINGS / MODELS[key]
    text = read_text(str(path))
    [entry] = parse_archive(text, str(path)).entries
    return entry, elaborate(entry, str(path), text)


def _declared_constants(entry):
    """Definitions declared as ``Real name;`` (no parameters, no body)."""
    return {d.name for d in entry.definitions
            if isinstance(d, ir.FuncDecl) and d.params is None and d.body is None}


def _constants(section):
    return {k: _exact(v) for k, v in section.items() if not isinstance(v, dict)}


def _values(params, key):
    sec = params[SECTION[key]]
    vals = _constants(sec)
    vals.update({k: _exact(v) for k, v in sec["initial"].items()})
    return vals


def _inputs(params, key):
    return {k: _exact(v) for k, v in params[SECTION[key]]["inputs"].items()}


def test_sections(params):
    assert set(params) == {"drill", "basic"}
    for s in ("drill", "basic"):
        assert {"initial", "inputs"} <= set(params[s])


@pytest.mark.parametrize("key", sorted(MODELS))
def test_every_constant_of_the_model_is_given(params, key):
    entry, model = _model(key)
    declared = _declared_constants(entry)
    assert declared == set(model.constants)
    given = set(_constants(params[SECTION[key]]))
    assert declared <= given, f"missing: {sorted(declared - given)}"
    # initial state and inputs name program variables of the model
    names = {v.name for v in entry.program_variables}
    assert set(params[SECTION[key]]["initial"]) <= names
    assert set(params[SECTION[key]]["inputs"]) <= names


def test_sections_hold_nothing_but_constants_of_their_models(params):
    drill = set().union(*(_declared_constants(_model(k)[0]) for k in ("2", "3", "4")))
    assert set(_constants(params["drill"])) == drill
    assert set(_constants(params["basic"])) == _declared_constants(_model("1")[0])


@pytest.mark.parametrize("key", sorted(MODELS))
def test_initial_state_satisfies_the_problems_assumptions(params, key):
    _, model = _model(key)
    assumptions, _, _ = problem_parts(model.problem)
    vals = _values(params, key)
    assert evaluate.formula(assumptions, vals)          # exact, Fractions


def test_drill_parameters_are_plausible_in_si_units(params):
    p = _constants(params["drill"])
    ini = {k: _exact(v) for k, v in params["drill"]["initial"].items()}
    inp = _inputs(params, "2")
    # implant drilling: about 800-1500 rpm (the file's sources)
    assert 800 <= float(ini["w"]) / RPM <= 1500
    # the documented steady speeds u/c (no friction) and
    # (u - kfriction*wob*rob)/c (kinetic friction) lie in that range too
    friction = p["kfriction"] * inp["wob"] * p["rob"]
    for w_ss in (inp["u"] / p["c"], (inp["u"] - friction) / p["c"]):
        assert 800 <= float(w_ss) / RPM <= 1500, float(w_ss)
    # the initial w is the steady speed with kinetic friction, as documented
    assert ini["w"] == (inp["u"] - friction) / p["c"]
    # feed about 1 mm/s at the nominal inputs: pos' = a1*wob + a2*w
    feed = p["a1"] * inp["wob"] + p["a2"] * ini["w"]
    assert F(5, 10000) <= feed <= F(2, 1000)
    # axial force 12-24 N (1.2-2.4 kgf), torque a few N*cm
    assert 12 <= inp["wob"] <= 24
    assert F(1, 100) <= inp["u"] <= F(5, 100)
    # the drill turns and starts from rest: friction torques below u
    assert friction < inp["u"]
    assert p["sfriction"] * inp["wob"] * p["rob"] < inp["u"]
    assert p["sfriction"] >= p["kfriction"] > 0
    # nerve some millimetres deep (10 mm planned + 2 mm safety zone); 2 mm pilot drill
    assert F(5, 1000) <= p["d"] <= F(3, 100)
    assert p["rob"] == F(1, 1000)
    # sampling period: 1-10 ms, much shorter than the spin-down time Jr/c
    assert F(1, 1000) <= p["T"] <= F(1, 100)
    assert p["Jr"] / p["c"] == F(1, 5) and p["T"] < p["Jr"] / p["c"] / 10
    # stopping distance at the start: small but positive and below d - pos
    stop = p["a2"] * p["Jr"] * ini["w"] / p["c"]
    assert 0 < stop < p["d"] - ini["pos"]
    # the header's claim about the figure-5 variant: its necessary condition
    # a2*kfriction*rob*(T/(2*Jr) + 1/c) > a1 fails here
    assert not p["a2"] * p["kfriction"] * p["rob"] * (p["T"] / (2 * p["Jr"]) + 1 / p["c"]) \
        > p["a1"]


def test_documented_first_controller_run_of_model_4(params):
    # the comment's numbers: rate 550 rad/s^2, wFinal 112.75, check passes
    p = _constants(params["drill"])
    ini = {k: _exact(v) for k, v in params["drill"]["initial"].items()}
    inp = _inputs(params, "4")
    friction = p["kfriction"] * inp["wob"] * p["rob"]
    r = (inp["u"] - friction) / p["Jr"]
    assert r == 550
    w_final = ini["w"] + r * p["T"]
    assert w_final == F(11275, 100)
    pos_final = ini["pos"] + p["a1"] * inp["wob"] * p["T"] \
        + p["a2"] * (r * p["T"] ** 2 / 2 + ini["w"] * p["T"])
    assert abs(pos_final - F(473, 10**8)) <= F(5, 10**9)      # "4.73e-6 m", 3 digits
    assert p["a2"] * p["Jr"] * w_final / p["c"] <= p["d"] - pos_final


def test_basic_parameters(params):
    p = _constants(params["basic"])
    ini = {k: _exact(v) for k, v in params["basic"]["initial"].items()}
    force = _inputs(params, "1")["force"]
    assert p["fs"] >= p["fk"] > 0 and p["m"] > 0 and p["B"] > 0
    assert p["B"] == p["fk"] / p["m"]              # "taken as fk/m"
    assert force > p["fs"]                         # can start from rest
    assert ini["vel"] == 0 and ini["pos"] == 0


def test_model_1_reaches_the_event_surface_where_the_comment_says(params):
    """By hand: pushing at acc = (force - fk)/m from rest, vel = acc*t and
    pos = acc*t^2/2 meet vel^2/(2B) = d - pos at
    t^2 = d / (acc^2/(2B) + acc/2); the file says about 50 ms, 11.5 mm, 0.45 m/s."""
    p = _constants(params["basic"])
    force = _inputs(params, "1")["force"]
    acc = (force - p["fk"]) / p["m"]
    t = math.sqrt(float(p["d"] / (acc**2 / (2 * p["B"]) + acc / 2)))
    assert abs(t - 0.050) < 0.001
    assert abs(float(acc) * t * t / 2 - 0.0115) < 0.0001
    assert abs(float(acc) * t - 0.45) < 0.01
    _, model = _model("1")
    tr = simulate(model, _values(params, "1"), Policy(inputs={"force": force}, seed=0,
                                                      iterations=1), iterations=1)
    [flow] = tr.flows
    assert flow.stop == "domain"
    assert abs(flow.duration - t) < 1e-8
    assert abs(tr.final["pos"] - float(acc) * t * t / 2) < 1e-9


# -------------------------------------------------------------- simulation
# (model, iterations, longest flow per iteration, random order of choices)
RUNS = [("1", 30, 0.02, True), ("2", 12, 1.0, False), ("3", 12, 1.0, False),
        ("4", 60, None, False)]


def _simulate(params, key, iterations, max_duration, random_order, seed=3):
    _, model = _model(key)
    pol = Policy(inputs=_inputs(params, key), seed=seed, max_duration=max_duration,
                 iterations=iterations, random_order=random_order)
    return simulate(model, _values(params, key), pol, iterations=iterations)


REL = 1e-9      # float rounding on the boundary (pos ~ 1e-2 m: 1e-11 m)


@pytest.mark.parametrize("key,iterations,max_duration,random_order", RUNS,
                         ids=[f"model{r[0]}" for r in RUNS])
def test_simulation_is_safe_and_moves(params, key, iterations, max_duration, random_order):
    tr = _simulate(params, key, iterations, max_duration, random_order)
    assert tr.status == "completed" and tr.iterations == iterations, tr.message
    d = float(_constants(params[SECTION[key]])["d"])
    pts = [{k: float(v) for k, v in p.state} for p in tr.points]
    poss = [e["pos"] for e in pts]
    # safety: never past the nerve, and the stopping condition is kept
    for e in pts:
        assert e["pos"] <= d * (1 + REL), e
        if key == "1":
            assert e["vel"] ** 2 / (2 * e["B"]) <= (d - e["pos"]) + REL * d, e
        else:
            assert e["a2"] * e["Jr"] * e["w"] / e["c"] <= (d - e["pos"]) + REL * d, e
    # the drill moves down, and never back up (pos' = vel >= 0, a1*wob + a2*w >= 0)
    assert poss[-1] > poss[0] + 1e-4
    assert all(b >= a - REL * d for a, b in zip(poss, poss[1:]))
    if key != "1":
        # the mean feed before the stopping surface: about 1 mm/s (0.5-2 mm/s)
        t_end = tr.points[-1].time
        assert t_end > 0
        assert 0.5e-3 <= (poss[-1] - poss[0]) / t_end <= 2e-3


def test_simulation_is_deterministic(params):
    a = _simulate(params, "1", 10, 0.02, True, seed=9)
    b = _simulate(params, "1", 10, 0.02, True, seed=9)
    assert a.decisions == b.decisions and a.points == b.points


def test_model_2_coasts_along_the_stopping_surface(params):
    """Model 2 with the nominal inputs reaches the stopping surface
    M = pos + a2*Jr*w/c = d after about 10.8 s (by hand: w(t) = 150 - 40 e^(-5t),
    pos' = a1*wob + a2*w). There both guards fail, wob = u = 0 and
    M' = a1*wob + a2*u/c = 0: the inside ODE (domain M <= d) may run for
    its full second each iteration while the drill coasts towards d
    (w decays with Jr/c = 0.2 s). After 20 one-second iterations the clock
    must be past 19 s and the drill within a micrometre of d, not above it."""
    tr = _simulate(params, "2", 20, 1.0, False)
    d = float(_constants(params["drill"])["d"])
    assert tr.status == "completed"
    assert tr.points[-1].time > 19.0, \
        f"the clock stopped at {tr.points[-1].time:.6g} s: flows at the surface were " \
        f"{[round(f.duration, 9) for f in tr.flows[-5:]]}"
    assert d - 1e-6 < tr.final["pos"] <= d * (1 + REL)
