"""Controller monitors (drillsmt/monitor.py, ``python -m drillsmt monitor``).

The figure-5 decision of the paper is rejected by model 4's monitor and
accepted by the flawed variant's (it mirrors its model); a safe decision is
accepted; on random pre-states and choices the Python monitor, the C
monitor and the exact reference (rationals) agree, and the float monitors
never accept what the exact reference rejects; every decision of a
``simulate`` run of models 4 and 5 is accepted; the C compiles with
``gcc -std=c99 -Wall -Werror``.
"""

from __future__ import annotations

import importlib.util
import os
import random
import shutil
import subprocess
import sys
import time
from fractions import Fraction as F

import pytest

from conftest import ENCODINGS, ROOT
from drillsmt import monitor
from drillsmt.commands.common import models

MODEL4 = ENCODINGS / "4-time-triggered.kyx"
MODEL5 = ENCODINGS / "5-exact-drift.kyx"
QUAD = ENCODINGS / "flawed" / "4-quadratic-bound-both-signs.kyx"
GCC = shutil.which("gcc")
CFLAGS = ["-std=c99", "-Wall", "-Werror"]

# the paper's figure 5 (issue 16): every constant 1, T = 3
FIG5_PRE = dict(a1=1, a2=1, c=1, Jr=1, d=1, rob=1, sfriction=1, kfriction=1, T=3,
                pos=0.9, w=0.05, wob=0, u=0, friction=0, t=0, posFinal=0, wFinal=0)
FIG5_CHOICE = dict(wob=1, u=0.5)
SAFE_PRE = dict(FIG5_PRE, pos=0)
SAFE_CHOICE = dict(wob=0.001, u=0.001)


def _model(path):
    return models(str(path), first=True)[0]


def _python_monitor(path, tmp_path, name):
    files = monitor.generate(_model(path), "py", name, str(path))
    (tmp_path / f"{name}.py").write_text(files[f"{name}.py"])
    spec = importlib.util.spec_from_file_location(name, tmp_path / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_DRIVER = """#include <stdio.h>
#include "{name}.h"
int main(void)
{{
    {name}_pre p;
    {name}_choice c;
    for (;;) {{
{reads}
        printf("%d\\n", {name}(&p, &c));
    }}
    return 0;
}}
"""


class CMonitor:
    """The C monitor compiled with a driver reading hex floats on stdin."""

    def __init__(self, path, tmp_path, name):
        ctrl = monitor.controller(_model(path))
        for f, text in monitor.generate(_model(path), "c", name, str(path)).items():
            (tmp_path / f).write_text(text)
        self.fields = [("p", n) for n in ctrl.constants + ctrl.state_vars] + \
                      [("c", x) for x in ctrl.choices]
        reads = "\n".join(f'        if (scanf("%lf", &{s}.{monitor.c_ident(n)}) != 1) '
                          f'return 0;' for s, n in self.fields)
        (tmp_path / "driver.c").write_text(_DRIVER.format(name=name, reads=reads))
        self.exe = tmp_path / f"{name}_driver"
        subprocess.run([GCC, *CFLAGS, "-o", str(self.exe), str(tmp_path / "driver.c"),
                        str(tmp_path / f"{name}.c")], check=True, capture_output=True,
                       text=True)

    def __call__(self, cases):
        lines = []
        for pre, ch in cases:
            vals = [pre.get(n, 0.0) if s == "p" else ch[n] for s, n in self.fields]
            lines.append(" ".join(float(v).hex() for v in vals))
        out = subprocess.run([str(self.exe)], input="\n".join(lines) + "\n", check=True,
                             capture_output=True, text=True).stdout.split()
        assert len(out) == len(cases)
        return [o == "1" for o in out]


need_gcc = pytest.mark.skipif(GCC is None, reason="gcc is not installed")


# ---------------------------------------------------------- the paper's figure 5
def test_model_4_rejects_figure_5_and_accepts_a_safe_decision(tmp_path):
    m4 = _python_monitor(MODEL4, tmp_path, "m4")
    ctrl = monitor.controller(_model(MODEL4))
    assert ctrl.choices == ("wob", "u")
    assert m4.monitor(FIG5_PRE, FIG5_CHOICE) is False
    assert monitor.exact(ctrl, FIG5_PRE, FIG5_CHOICE) is False
    assert m4.monitor(SAFE_PRE, SAFE_CHOICE) is True
    assert monitor.exact(ctrl, SAFE_PRE, SAFE_CHOICE) is True


def test_the_flawed_quadratic_bound_accepts_figure_5(tmp_path):
    mq = _python_monitor(QUAD, tmp_path, "mq")
    assert mq.monitor(FIG5_PRE, FIG5_CHOICE) is True
    assert monitor.exact(monitor.controller(_model(QUAD)), FIG5_PRE, FIG5_CHOICE) is True


def test_model_5_rejects_figure_5_too(tmp_path):
    # h0 = 0.05, k = a1*wob + a2*(u - friction)/c = 0.5: h0 - k*T < 0
    m5 = _python_monitor(MODEL5, tmp_path, "m5")
    assert m5.monitor(FIG5_PRE, FIG5_CHOICE) is False
    assert m5.monitor(SAFE_PRE, SAFE_CHOICE) is True


@need_gcc
def test_c_monitors_on_figure_5(tmp_path):
    (tmp_path / "4").mkdir()
    (tmp_path / "q").mkdir()
    c4 = CMonitor(MODEL4, tmp_path / "4", "m4")
    cq = CMonitor(QUAD, tmp_path / "q", "mq")
    assert c4([(FIG5_PRE, FIG5_CHOICE), (SAFE_PRE, SAFE_CHOICE)]) == [False, True]
    assert cq([(FIG5_PRE, FIG5_CHOICE), (SAFE_PRE, SAFE_CHOICE)]) == [True, True]


def test_the_choice_is_the_controllers_output(tmp_path):
    # the `wob := 0` alternative passes every test, but the real controller
    # chose wob = 1: accepting it would let the unchecked input through
    m4 = _python_monitor(MODEL4, tmp_path, "m4")
    assert m4.monitor(FIG5_PRE, dict(wob=0, u=0)) is True
    assert m4.monitor(FIG5_PRE, dict(wob=1, u=0)) is False


def test_non_finite_or_missing_inputs(tmp_path):
    m4 = _python_monitor(MODEL4, tmp_path, "m4")
    assert m4.monitor(dict(SAFE_PRE, w=float("nan")), SAFE_CHOICE) is False
    assert m4.monitor(SAFE_PRE, dict(SAFE_CHOICE, wob=float("inf"))) is False
    assert m4.monitor(dict(SAFE_PRE, c=0.0), SAFE_CHOICE) is False     # a2*Jr*w/c: undefined
    with pytest.raises(KeyError):
        m4.monitor({k: v for k, v in SAFE_PRE.items() if k != "d"}, SAFE_CHOICE)


# ------------------------------------------------------------ the interval runtime
def test_interval_helpers_enclose_the_exact_results(tmp_path):
    # 0.1 + 0.2, 0.1 * 3, 1 / 3 are inexact in doubles: their intervals
    # must contain the exact rational results and be at most 2 ulps wide
    m = _python_monitor(MODEL4, tmp_path, "m4")
    rnd = random.Random(7)
    for _ in range(2000):
        a, b = rnd.uniform(-5, 5), rnd.choice([rnd.uniform(-5, 5), 0.1, 3.0, 1e-300, 1e300])
        A, B = m._point(a), m._point(b)
        for op, exact in ((m._add, F(a) + F(b)), (m._sub, F(a) - F(b)),
                          (m._mul, F(a) * F(b)), (m._div, F(a) / F(b) if b else None)):
            lo, hi = op(A, B)
            if exact is None:
                assert lo != lo
                continue
            assert F(lo) <= exact <= F(hi), (op.__name__, a, b)
    # exact results stay points (so that `w = 0`, `u - friction = 0` can be certain)
    assert m._mul(m._point(1.0), m._point(0.001)) == (0.001, 0.001)
    assert m._sub(m._point(0.001), m._point(0.001)) == (0.0, 0.0)
    assert m._div(m._point(0.0), m._point(4e-05)) == (0.0, 0.0)
    assert m._div(m._point(3.0), m._point(1.5)) == (2.0, 2.0)
    lo, hi = m._div(m._point(1.0), m._point(3.0))
    assert lo < hi and F(lo) < F(1, 3) < F(hi)
    # three-valued comparisons
    third = m._div(m._point(1.0), m._point(3.0))
    assert m._le(third, third) is None and m._lt(m._point(0.0), third) is True
    assert m._eq(m._point(2.0), m._point(2.0)) is True and m._ne(third, third) is None


# ------------------------------------------------------------- random agreement
NAMES = ["a1", "a2", "c", "Jr", "d", "rob", "sfriction", "kfriction", "T", "pos", "w"]
TIES = [0.0, 0.25, 0.5, 1.0, 2.0, 3.0]


def _sample(rnd):
    """A pre-state and a choice: mostly within the model's assumptions,
    sometimes not; a third of the values from a few round numbers, so that
    ties (w = 0, u = friction, a guard met with equality) happen."""
    def num(lo, hi):
        r = rnd.random()
        if r < 0.3:
            return rnd.choice(TIES)
        if r < 0.35:
            return rnd.uniform(-1, 0)             # outside the assumptions
        return rnd.uniform(lo, hi)
    pre = {n: num(0.01, 2.0) for n in NAMES}
    pre["d"] = num(0.0, 3.0)
    pre["T"] = num(0.01, 3.0)
    pre["w"] = rnd.choice([0.0, num(0.0, 2.0)])
    pre.update(wob=0.0, u=0.0, friction=0.0, t=0.0, posFinal=0.0, wFinal=0.0)
    choice = {"wob": rnd.choice([0.0, num(0.0, 2.0)]), "u": rnd.choice([0.0, num(0.0, 2.0)])}
    return pre, choice


def _agreement(path, tmp_path, n, seed):
    name = "m_" + path.stem.replace("-", "_")
    ctrl = monitor.controller(_model(path))
    py = _python_monitor(path, tmp_path, name)
    rnd = random.Random(seed)
    cases = [_sample(rnd) for _ in range(n)]
    t0 = time.perf_counter()
    p = [py.monitor(pre, ch) for pre, ch in cases]
    t_py = time.perf_counter() - t0
    t0 = time.perf_counter()
    e = [monitor.exact(ctrl, pre, ch) for pre, ch in cases]
    t_ex = time.perf_counter() - t0
    c = CMonitor(path, tmp_path, name)(cases) if GCC else p
    print(f"{path.name}: seed {seed}, {n} cases: accepted python {sum(p)}, C {sum(c)}, "
          f"exact {sum(e)}; python = C on {sum(x == y for x, y in zip(p, c))}, "
          f"python = exact on {sum(x == y for x, y in zip(p, e))}; "
          f"python {t_py:.2f} s, exact {t_ex:.2f} s")
    assert p == c                                          # the same IEEE operations
    unsound = [cases[i] for i in range(n) if p[i] and not e[i]]
    assert not unsound, unsound[:3]                        # never accepts what exact rejects
    conservative = sum(1 for i in range(n) if e[i] and not p[i])
    assert conservative <= n // 100, conservative          # ties too close to call: rare
    assert 0.1 * n < sum(e) < 0.9 * n                      # both answers are exercised
    return conservative


@pytest.mark.parametrize("path", [MODEL4, QUAD, MODEL5], ids=lambda p: p.stem)
def test_python_c_and_exact_agree_quick(path, tmp_path):
    _agreement(path, tmp_path, 400, seed=2026)


@pytest.mark.slow
@pytest.mark.parametrize("path", [MODEL4, MODEL5], ids=lambda p: p.stem)
def test_python_c_and_exact_agree_on_10000(path, tmp_path):
    _agreement(path, tmp_path, 10_000, seed=16)


# ------------------------------------------------------- decisions of simulate runs
def _near_nerve_params(tmp_path):
    """encodings/parameters.toml with the tip 30 micrometres before the
    point where the checks must switch the inputs off."""
    text = (ENCODINGS / "parameters.toml").read_text()
    start = text.index("[drill.initial]")
    end = text.index("[drill.inputs]")
    stop = F("4.0e-6") * F("4.0e-5") * 110 / F("2.0e-4")
    pos = F("0.012") - stop - F("30e-6")
    out = tmp_path / "near.toml"
    out.write_text(text[:start] + f"[drill.initial]\npos = {float(pos)!r}\nw = 110.0\n\n"
                   + text[end:])
    return str(out)


def _decisions(path, pfile, iterations):
    """(pre, choice) of every iteration of a ``simulate`` run (the command's
    own engine: ``commands.simulate.run_model``)."""
    from drillsmt.commands.simulate import run_model
    from drillsmt.dynamics import parameters as params
    m = _model(path)
    pset = params.for_model(m.constants, params.load(pfile))
    trace = run_model(m, pset, iterations, None)
    assert trace.status == "completed"
    ctrl = monitor.controller(m)
    out, last = [], trace.points[0].env()
    by_iter = {}
    for p in trace.points[1:]:
        by_iter.setdefault(p.iteration, []).append(p)
    for i in range(1, trace.iterations + 1):
        pts = by_iter[i]
        discrete = [p for p in pts if p.flow == -1]
        choice = {x: discrete[-1].env()[x] for x in ctrl.choices}
        out.append((dict(last), choice))
        last = pts[-1].env()
    return ctrl, out


@pytest.mark.parametrize("path", [MODEL4, MODEL5], ids=lambda p: p.stem)
def test_every_decision_of_a_simulate_run_is_accepted(path, tmp_path):
    name = "m_" + path.stem.replace("-", "_")
    py = _python_monitor(path, tmp_path, name)
    cases = []
    for pfile, n in ((str(ENCODINGS / "parameters.toml"), 3), (_near_nerve_params(tmp_path), 14)):
        ctrl, ds = _decisions(path, pfile, n)
        cases += ds
    # the runs reach the switching point: some decisions turn an input off
    assert any(ch["wob"] == 20 and ch["u"] == F("0.03") for _, ch in cases)
    assert any(ch["wob"] == 0 or ch["u"] == 0 for _, ch in cases)
    for pre, ch in cases:
        assert py.monitor(pre, ch) is True, (pre, ch)
        assert monitor.exact(ctrl, pre, ch) is True
    if GCC:
        fl = [({k: float(v) for k, v in pre.items()}, {k: float(v) for k, v in ch.items()})
              for pre, ch in cases]
        # the C monitor gets doubles: the parameters' decimals rounded
        assert all(CMonitor(path, tmp_path, name)(fl))


# ----------------------------------------------------------------- generation
@need_gcc
@pytest.mark.parametrize("path", sorted(ENCODINGS.glob("*.kyx")) +
                         sorted((ENCODINGS / "flawed").glob("*.kyx")), ids=lambda p: p.stem)
def test_the_c_compiles_with_strict_warnings(path, tmp_path):
    name = "m_" + path.stem.replace("-", "_")
    for f, text in monitor.generate(_model(path), "c", name, str(path)).items():
        (tmp_path / f).write_text(text)
    p = subprocess.run([GCC, *CFLAGS, "-pedantic", "-c", str(tmp_path / f"{name}.c"),
                        "-o", str(tmp_path / f"{name}.o")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


def test_cli_writes_the_monitor(tmp_path):
    out = tmp_path / "out"
    for lang, files in (("python", ["monitor_4_time_triggered.py"]),
                        ("c", ["monitor_4_time_triggered.h", "monitor_4_time_triggered.c"])):
        p = subprocess.run([sys.executable, "-m", "drillsmt", "monitor", str(MODEL4), "--lang",
                            lang, "-o", str(out)], cwd=ROOT, capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        for f in files:
            assert (out / f).is_file() and str(out / f) in p.stdout
    text = (out / "monitor_4_time_triggered.py").read_text()
    assert "import drillsmt" not in text and "from drillsmt" not in text     # standalone


def test_cli_rejects_a_controller_it_cannot_translate(tmp_path):
    f = tmp_path / "loop.kyx"
    f.write_text('ArchiveEntry "l"\nProgramVariables Real x; End.\n'
                 "Problem x >= 0 -> [{ {x := x + 1;}* ; {x' = 1} }*] x >= 0 End.\nEnd.\n")
    p = subprocess.run([sys.executable, "-m", "drillsmt", "monitor", str(f), "-o",
                        str(tmp_path / "o")], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 2 and "loop inside the controller" in p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "o").exists()


def test_controller_is_the_prefix_before_the_ode():
    ctrl = monitor.controller(_model(MODEL4))
    assert len(ctrl.paths) == 16               # 2 * 2 * 2 choices * 2 branches of the if
    from drillsmt.frontend import printer
    text = printer.program(ctrl.program)
    assert text.rstrip().endswith("t := 0;") and "'" not in text
    # model 1: the plant is a choice of two flows; the controller ends before it
    m1 = monitor.controller(_model(ENCODINGS / "1-basic-motion.kyx"))
    assert "'" not in printer.program(m1.program) and m1.choices


def test_a_guard_met_within_an_ulp_is_rejected_not_accepted(tmp_path):
    # model 5 coasting in u only: the guard is u*T <= d - pos. In doubles
    # 0.1*3 rounds up to the double d0 = 0.30000000000000004, the exact
    # product of the double 0.1 and 3 lies just below it: exactly, d0 passes
    # the guard, but the rounded product's interval straddles d0, so the
    # float monitor cannot tell and rejects (its margin); two ulps above
    # d0 it is certain and accepts
    import math
    m5 = _python_monitor(MODEL5, tmp_path, "m5")
    ctrl = monitor.controller(_model(MODEL5))
    d0 = 0.1 * 3
    assert F(0.1) * 3 < F(d0)
    pre = dict(FIG5_PRE, a2=1.0, c=1.0, Jr=1.0, T=3.0, w=0.0, pos=0.0, d=d0)
    choice = dict(wob=0.0, u=0.1)
    assert monitor.exact(ctrl, pre, choice) is True
    assert m5.monitor(pre, choice) is False
    above = dict(pre, d=math.nextafter(math.nextafter(d0, 1), 1))
    assert m5.monitor(above, choice) is True
    below = dict(pre, d=math.nextafter(d0, 0))         # below the exact product: rejected
    assert monitor.exact(ctrl, below, choice) is False and m5.monitor(below, choice) is False
    if GCC:
        c = CMonitor(MODEL5, tmp_path, "m5")
        assert c([(pre, choice), (above, choice), (below, choice)]) == [False, True, False]


def test_cli_usage_errors(tmp_path):
    def run(*args):
        p = subprocess.run([sys.executable, "-m", "drillsmt", "monitor", *args], cwd=ROOT,
                           capture_output=True, text=True)
        return p.returncode, p.stderr
    code, err = run(str(MODEL4), "-o", str(tmp_path), "--name", "1-bad")
    assert code == 2 and "expected an identifier" in err
    # the lemma of model 5 is loop- and ODE-free: there is no controller before a plant
    code, err = run(str(MODEL5), "-o", str(tmp_path), "--entry",
                    "Dental drill 5 lemma: the paper's check implies the exact-drift guard")
    assert code == 2 and "no ODE" in err and "Traceback" not in err
    code, err = run(str(MODEL5), "-o", str(tmp_path), "--entry", "nope")
    assert code == 2 and "no entry named 'nope'" in err
    assert list(tmp_path.iterdir()) == []


GENERIC = """ArchiveEntry "generic"
Definitions Real k; End.
ProgramVariables Real x; Real y; Real z; End.
Problem x >= 0 -> [{
  { y := *; ?(y^2 >= x*(1/3) & y != 0 -> y/y = 1); ++ y := -k; }
  { z := x + y^-1; ?(abs(z) <= max(k, 2) | !(min(z, x) > 1/10)); ++ ?(y = k <-> x = 0); z := 0; }
  {x' = 1}
}*] x >= 0 End.
End.
"""


def test_a_generic_controller_agrees_with_the_exact_reference(tmp_path):
    # implication, equivalence, negation, abs/min/max, a negative power, a
    # division that may be undefined (y = 0), two choices in sequence
    f = tmp_path / "generic.kyx"
    f.write_text(GENERIC)
    ctrl = monitor.controller(_model(f))
    assert ctrl.choices == ("y",) and len(ctrl.paths) == 4
    py = _python_monitor(f, tmp_path, "mg")
    vals = [-2.0, -1.0, -0.5, 0.0, 0.1, 1 / 3, 0.5, 1.0, 2.0, 3.0]
    cases = [({"k": k, "x": x, "y": 0.0, "z": 0.0}, {"y": y})
             for k in vals[::2] for x in vals for y in vals]
    p = [py.monitor(pre, ch) for pre, ch in cases]
    e = [monitor.exact(ctrl, pre, ch) for pre, ch in cases]
    assert not [c for c, a, b in zip(cases, p, e) if a and not b]     # sound
    assert sum(a == b for a, b in zip(p, e)) >= 0.95 * len(cases) and 0 < sum(e) < len(cases)
    if GCC:
        assert CMonitor(f, tmp_path, "mg")(cases) == p
