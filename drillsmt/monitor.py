"""Controller monitors generated from a verified model (ModelPlex style).

What it is for: a proof says that every run of the model's controller is
safe. A drill maker's real controller is a different program; a monitor
generated from the model checks each of its decisions at run time and
says whether the model's controller could have made it. If it could, the
proof covers the decision; if not, a fallback (stop the drill) takes over.
This is ModelPlex's *controller monitor* (Mitsch and Platzer, "ModelPlex:
verified runtime validation of verified cyber-physical system models"):
the formula <ctrl>(x+ = x for the chosen x), turned into code.

The controller is the loop body before its ODE (``controller``): for
model 4, ``wobCtrl; torqueCtrl; frictionCase; bounds; check; t := 0``.
The monitor is ``monitor(pre, choice) -> bool``: ``pre`` gives every
constant and state variable before the controller runs, ``choice`` the
value the real controller chose for each variable the model's controller
assigns with ``x := *``. It accepts exactly when some run of the
controller passes all of its tests, where

- ``x := *`` takes ``choice[x]``;
- ``a ++ b`` is either alternative (a disjunction), ``a; b`` runs b after
  a, ``x := e`` and ``?F`` as written (``if``/``else`` arrive here as the
  choice of two tested alternatives);
- at the end every chosen variable must still have its chosen value: the
  choice is what the real controller *outputs*. Without this, model 4's
  ``++ wob := 0`` alternative would make every decision acceptable (the
  run that switches the inputs off passes every test), while the drill
  would in fact run with the chosen, unchecked inputs.

The tests and the ODE's domain are not the same thing: the monitor checks
the controller only (the plant's domain is the physics, checked by a
ModelPlex *model* monitor, not built here). The Problem's assumptions on
the constants (a1 > 0, ...) are not checked either: they are the
deployment's obligation, as in ModelPlex.

Floating point. The generated code evaluates every term in interval
arithmetic over IEEE doubles, each bound rounded outward by one ulp
(``nextafter``; exact where it is certainly exact: a product with a zero
factor, a sum whose TwoSum error is zero). Round-to-nearest leaves the true
result strictly within half an ulp of the computed one, so each interval
contains the exact real value. Comparisons are three-valued (true, false,
unknown when the intervals overlap); a division whose divisor interval
contains 0, a NaN, an infinite input are unknown; formulas combine with
Kleene's logic, and a test passes only when *certainly* true. Hence the
monitor never accepts a decision that the exact guard, evaluated in
rationals on the same inputs (``exact``), rejects; it may reject a
decision within a few ulps of a guard's boundary (a margin that is not
fixed in advance but follows the magnitudes of the terms, as interval
arithmetic does). The Python and the C code perform the same IEEE
operations in the same order, so they agree bit for bit.

Layer: above the front end and beside the reports; outside the trusted
core. It generates code and evaluates a reference in rationals; it decides
no verdict and never calls a solver.
"""

from __future__ import annotations

import keyword
import re
from dataclasses import dataclass
from fractions import Fraction
from typing import Dict, List, Optional, Sequence, Tuple

from .errors import DrillsmtError
from .frontend import ir, printer
from .logic import evaluate

MAX_PATHS = 4096       # runs of the controller: one function each in the generated code


class MonitorError(DrillsmtError):
    """A controller the monitor generator cannot translate (a loop in it,
    an ODE inside a choice, a function it cannot enclose, too many paths)."""


# ------------------------------------------------------------ controller
@dataclass(frozen=True)
class Controller:
    """The part of a model a monitor checks."""
    name: str                         # the entry's name
    program: ir.Program               # the loop body before its ODE
    choices: Tuple[str, ...]          # variables assigned with := *, in order of appearance
    reads: Tuple[str, ...]            # names the controller reads (sorted): pre's keys it needs
    constants: Tuple[str, ...]        # the model's constants (sorted)
    state_vars: Tuple[str, ...]       # the model's state variables (sorted)
    paths: Tuple[Tuple[tuple, ...], ...]   # each run: ("assign", x, term) | ("any", x) | ("test", F)


def _body(problem: ir.Formula) -> ir.Program:
    f = problem
    while isinstance(f, ir.Imply):
        f = f.right
    if not isinstance(f, ir.Box):
        raise MonitorError("the Problem is not of the form assumptions -> [program] post")
    p = f.program
    return p.body if isinstance(p, ir.Loop) else p


def _has_ode(p: ir.Program) -> bool:
    if isinstance(p, ir.ODE):
        return True
    if isinstance(p, (ir.Seq, ir.Choice)):
        return _has_ode(p.left if isinstance(p, ir.Choice) else p.first) or \
            _has_ode(p.right if isinstance(p, ir.Choice) else p.second)
    if isinstance(p, (ir.Loop, ir.Dual)):
        return _has_ode(p.body if isinstance(p, ir.Loop) else p.program)
    return False


def _prefix(p: ir.Program) -> Tuple[Optional[ir.Program], bool]:
    """(the program before the first ODE, whether an ODE was found)."""
    if isinstance(p, ir.ODE):
        return None, True
    if isinstance(p, ir.Seq):
        a, found = _prefix(p.first)
        if found:
            return a, True
        b, found = _prefix(p.second)
        if a is None:
            return b, found
        return (ir.Seq(a, b) if b is not None else a), found
    if isinstance(p, ir.Choice) and _has_ode(p):
        # a plant that is a choice of flows (event-triggered models): the
        # controller ends before it, if every alternative starts with its ODE
        from .dynamics.execute import alternatives
        if all(_prefix(a) == (None, True) for a in alternatives(p)):
            return None, True
    if _has_ode(p):
        raise MonitorError(f"the ODE is inside a {type(p).__name__.lower()}: the controller "
                           f"is not a prefix of the loop body (`{printer.program(p)[:80]}`)")
    return p, False


def _paths(p: ir.Program, limit: int = MAX_PATHS) -> List[Tuple[tuple, ...]]:
    """Every run of ``p`` as a straight line of steps (choices expanded)."""
    if isinstance(p, ir.Assign):
        return [(("assign", p.var, p.term),)]
    if isinstance(p, ir.AssignAny):
        return [(("any", p.var),)]
    if isinstance(p, ir.Test):
        return [(("test", p.cond),)]
    if isinstance(p, ir.Seq):
        a, b = _paths(p.first, limit), _paths(p.second, limit)
        if len(a) * len(b) > limit:
            raise MonitorError(f"the controller has more than {limit} runs (choices "
                               "multiply): too many for a monitor of one function per run")
        return [x + y for x in a for y in b]
    if isinstance(p, ir.Choice):
        out = _paths(p.left, limit) + _paths(p.right, limit)
        if len(out) > limit:
            raise MonitorError(f"the controller has more than {limit} runs")
        return out
    if isinstance(p, ir.Loop):
        raise MonitorError("a loop inside the controller (before the ODE) is not supported: "
                           "its runs cannot be enumerated")
    raise MonitorError(f"cannot monitor `{printer.program(p)[:80]}` "
                       f"({type(p).__name__}) in the controller")


def _nodes(x):
    from .frontend.walk import nodes
    return nodes(x)


def _names(x, out: set) -> None:
    if isinstance(x, ir.Var):
        out.add(x.name)
    elif isinstance(x, tuple):
        for y in x:
            _names(y, out)
    elif hasattr(x, "__dataclass_fields__"):
        for f in x.__dataclass_fields__:
            if f != "pos":
                _names(getattr(x, f), out)


def controller(model) -> Controller:
    """The controller of an elaborated model (``frontend.elaborate.Model``)."""
    prog, found = _prefix(_body(model.problem))
    if not found:
        raise MonitorError("the loop body has no ODE: no controller before a plant")
    if prog is None:
        raise MonitorError("the loop body starts with its ODE: there is no controller")
    paths = _paths(prog)
    choices: List[str] = []
    for path in paths:
        for step in path:
            if step[0] == "any" and step[1] not in choices:
                choices.append(step[1])
    # what a run reads before it writes it: needed from ``pre``
    reads: set = set()
    for path in paths:
        written: set = set()
        for step in path:
            used: set = set()
            _names(step[2] if step[0] == "assign" else step[1] if step[0] == "test" else (),
                   used)
            reads |= used - written
            if step[0] in ("assign", "any"):
                written.add(step[1])
        # the final comparison of a chosen variable reads it too (a path
        # that never assigns it compares its pre value)
        reads |= set(choices) - written
    for path in paths:
        for step in path:
            if step[0] != "any":
                _check_supported(step[2] if step[0] == "assign" else step[1])
    return Controller(model.name, prog, tuple(choices), tuple(sorted(reads)),
                      tuple(sorted(model.constants)), tuple(sorted(model.state_vars)),
                      tuple(paths))


_FUNCS = ("abs", "min", "max")


def _int_exponent(e) -> Optional[int]:
    """The integer of an exponent ``n`` or ``-n`` written as a number, else None."""
    if isinstance(e, ir.Number) and e.value.denominator == 1:
        return int(e.value)
    if isinstance(e, ir.Neg):
        n = _int_exponent(e.arg)
        return None if n is None else -n
    return None


def _check_supported(x) -> None:
    if isinstance(x, (ir.Number, ir.Var, ir.TrueF, ir.FalseF)):
        return
    if isinstance(x, ir.Neg):
        return _check_supported(x.arg)
    if isinstance(x, ir.BinOp):
        if x.op == "^":
            if _int_exponent(x.right) is None:
                raise MonitorError(f"`{printer.term(x)}`: only integer powers can be monitored")
            return _check_supported(x.left)
        _check_supported(x.left)
        return _check_supported(x.right)
    if isinstance(x, ir.FuncApp) and x.name in _FUNCS and len(x.args) == (1 if x.name == "abs"
                                                                              else 2):
        for a in x.args:
            _check_supported(a)
        return
    if isinstance(x, ir.Cmp):
        _check_supported(x.left)
        return _check_supported(x.right)
    if isinstance(x, ir.Not):
        return _check_supported(x.arg)
    if isinstance(x, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
        _check_supported(x.left)
        return _check_supported(x.right)
    try:
        what = f"`{printer.term(x) if isinstance(x, ir.FuncApp) else printer.formula(x)}`"
    except Exception:       # a node the printer does not know
        what = type(x).__name__
    raise MonitorError(f"cannot monitor {what}: the generator encloses + - * / ^n, "
                       f"abs, min, max and comparisons")


# ------------------------------------------------------ exact reference
def _q(v) -> Fraction:
    if isinstance(v, bool):
        raise MonitorError(f"expected a number, found {v!r}")
    return Fraction(v)          # a float is the exact rational it denotes


def _rterm(t, env) -> Optional[Fraction]:
    """A term in rationals by the checker's exact evaluator; None where it
    is undefined (x/0, 0^-1)."""
    try:
        return evaluate.term(t, env)
    except evaluate.NotExact:
        return None


def _and(a, b):
    if a is False or b is False:
        return False
    return True if a is True and b is True else None


def _not(a):
    return None if a is None else not a


def _rformula(f, env):
    """Kleene's three values: an atom with an undefined term is unknown."""
    if isinstance(f, ir.TrueF):
        return True
    if isinstance(f, ir.FalseF):
        return False
    if isinstance(f, ir.Cmp):
        a, b = _rterm(f.left, env), _rterm(f.right, env)
        if a is None or b is None:
            return None
        return {"<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b, "=": a == b,
                "!=": a != b}[f.op]
    if isinstance(f, ir.Not):
        return _not(_rformula(f.arg, env))
    a, b = _rformula(f.left, env), _rformula(f.right, env)
    if isinstance(f, ir.And):
        return _and(a, b)
    if isinstance(f, ir.Or):
        return _not(_and(_not(a), _not(b)))
    if isinstance(f, ir.Imply):
        return _not(_and(a, _not(b)))
    return None if a is None or b is None else a == b


def exact(ctrl: Controller, pre: Dict[str, object], choice: Dict[str, object]) -> bool:
    """The reference: the controller monitor evaluated in exact rationals
    (floats taken as the rationals they denote), by interpreting the
    controller's IR directly (not its enumerated paths). True when some run
    with ``choice`` passes every test certainly and ends with every chosen
    variable at its chosen value."""
    env = {k: _q(pre[k]) for k in ctrl.reads}
    ch = {k: _q(choice[k]) for k in ctrl.choices}

    def runs(p, e):
        if isinstance(p, ir.Assign):
            v = _rterm(p.term, e)
            if v is not None:            # x := e/0 has no run
                yield {**e, p.var: v}
        elif isinstance(p, ir.AssignAny):
            yield {**e, p.var: ch[p.var]}
        elif isinstance(p, ir.Test):
            if _rformula(p.cond, e) is True:
                yield e
        elif isinstance(p, ir.Seq):
            for e1 in runs(p.first, e):
                yield from runs(p.second, e1)
        elif isinstance(p, ir.Choice):
            yield from runs(p.left, e)
            yield from runs(p.right, e)
        else:
            raise MonitorError(f"cannot run {type(p).__name__}")

    return any(all(e.get(x) == ch[x] for x in ctrl.choices) for e in runs(ctrl.program, env))


# ------------------------------------------------------- code generation
def _hex(x: float) -> str:
    return float.hex(x)


def _enclose(q: Fraction) -> Tuple[float, float]:
    """The tightest double interval around the rational ``q``."""
    import math
    try:
        f = float(q)
    except OverflowError:
        raise MonitorError(f"the constant {q} is beyond the range of doubles") from None
    if Fraction(f) == q:
        return f, f
    lo = f if Fraction(f) < q else math.nextafter(f, -math.inf)
    hi = f if Fraction(f) > q else math.nextafter(f, math.inf)
    return lo, hi


class _Emitter:
    """Terms and formulas as expressions over interval helpers; the Python
    and the C emitter differ in spelling only."""

    def __init__(self, lang: str):
        self.lang = lang
        self.consts: Dict[Tuple[float, float], str] = {}
        self.used: set = set()

    def var(self, name: str) -> str:
        return "v_" + c_ident(name) if self.lang == "c" else "v_" + py_ident(name)

    def const(self, q: Fraction) -> str:
        iv = _enclose(q)
        if iv not in self.consts:
            self.consts[iv] = f"K{len(self.consts)}"
        return self.consts[iv]

    def call(self, fn: str, *args: str) -> str:
        self.used.add(fn)
        pre = "dsm_" if self.lang == "c" else "_"
        return f"{pre}{fn}({', '.join(args)})"

    def term(self, t) -> str:
        if isinstance(t, ir.Number):
            return self.const(t.value)
        if isinstance(t, ir.Var):
            return self.var(t.name)
        if isinstance(t, ir.Neg):
            return self.call("neg", self.term(t.arg))
        if isinstance(t, ir.FuncApp):
            return self.call(t.name, *[self.term(a) for a in t.args])
        if t.op == "^":
            n = _int_exponent(t.right)
            base = self.term(t.left)
            if n < 0:
                return self.call("div", self.const(Fraction(1)), self.call("pow", base, str(-n)))
            return self.call("pow", base, str(n))
        fn = {"+": "add", "-": "sub", "*": "mul", "/": "div"}[t.op]
        return self.call(fn, self.term(t.left), self.term(t.right))

    def formula(self, f) -> str:
        if isinstance(f, ir.TrueF):
            return "True" if self.lang == "py" else "DSM_TRUE"
        if isinstance(f, ir.FalseF):
            return "False" if self.lang == "py" else "DSM_FALSE"
        if isinstance(f, ir.Cmp):
            fn = {"<": "lt", "<=": "le", ">": "gt", ">=": "ge", "=": "eq", "!=": "ne"}[f.op]
            return self.call(fn, self.term(f.left), self.term(f.right))
        if isinstance(f, ir.Not):
            return self.call("not", self.formula(f.arg))
        fn = {ir.And: "and", ir.Or: "or", ir.Imply: "imp", ir.Equiv: "equiv"}[type(f)]
        return self.call(fn, self.formula(f.left), self.formula(f.right))


_C_KEYWORDS = set("""auto break case char const continue default do double else enum extern
float for goto if inline int long register restrict return short signed sizeof static struct
switch typedef union unsigned void volatile while _Bool _Complex _Imaginary""".split())


def c_ident(name: str) -> str:
    """A kyx identifier as a C field name (C keywords get a trailing _)."""
    s = re.sub(r"\W", "_", name)
    return s + "_" if s in _C_KEYWORDS or s.startswith("dsm_") else s


def py_ident(name: str) -> str:
    s = re.sub(r"\W", "_", name)
    return s + "_" if keyword.iskeyword(s) else s


def module_name(path: str) -> str:
    """``encodings/4-time-triggered.kyx`` -> ``monitor_4_time_triggered``."""
    import os
    stem = os.path.splitext(os.path.basename(path))[0]
    return "monitor_" + re.sub(r"\W+", "_", stem).strip("_").lower()


def _path_lines(em: _Emitter, path, ctrl: Controller, indent: str) -> Tuple[List[str], set]:
    """The body of one path's function: (lines, the variables it reads
    from pre before writing them)."""
    lines, written, first_read = [], set(), set()

    def note_reads(x):
        used: set = set()
        _names(x, used)
        first_read.update(used - written)

    py = em.lang == "py"
    for step in path:
        kind = step[0]
        if kind == "assign":
            note_reads(step[2])
            lines.append(f"{indent}{em.var(step[1])} = {em.term(step[2])}"
                         + ("" if py else ";"))
            # x := e/0 has no run (only a division can make a value undefined)
            if any(isinstance(n, ir.BinOp) and n.op in ("/", "^") for n in _nodes(step[2])):
                if not py:
                    lines.append(f"{indent}if (dsm_undefined({em.var(step[1])})) return 0;")
                    em.used.add("undefined")
                else:
                    lines.append(f"{indent}if _undef({em.var(step[1])}): return False")
            written.add(step[1])
        elif kind == "any":
            src = f"ch_{py_ident(step[1])}" if py else f"dsm_point(choice->{c_ident(step[1])})"
            if not py:
                em.used.add("point")
            lines.append(f"{indent}{em.var(step[1])} = {src}" + ("" if py else ";"))
            written.add(step[1])
        else:
            note_reads(step[1])
            cond = em.formula(step[1])
            lines.append(f"{indent}if {cond} is not True: return False" if py else
                         f"{indent}if ({cond} != DSM_TRUE) return 0;")
    last = {}
    for step in path:
        if step[0] in ("assign", "any"):
            last[step[1]] = step[0]
    for x in ctrl.choices:
        if last.get(x) == "any":
            continue            # x still holds the chosen value: equal by construction
        if x not in written:
            first_read.add(x)
        src = f"ch_{py_ident(x)}" if py else f"dsm_point(choice->{c_ident(x)})"
        cond = em.call("eq", em.var(x), src)
        lines.append(f"{indent}if {cond} is not True: return False" if py else
                     f"{indent}if ({cond} != DSM_TRUE) return 0;")
    lines.append(f"{indent}return True" if py else f"{indent}return 1;")
    return lines, first_read


def _assigned(path) -> List[str]:
    out = []
    for step in path:
        if step[0] in ("assign", "any") and step[1] not in out:
            out.append(step[1])
    return out


_PY_RUNTIME = '''
import math
from fractions import Fraction

_INF = math.inf
_NAN = (math.nan, math.nan)         # an undefined value (x/0, NaN input)


def _up(x):
    return math.nextafter(x, _INF)


def _dn(x):
    return math.nextafter(x, -_INF)


def _point(x):
    """An input as an interval: a float is exact; another number is enclosed."""
    if isinstance(x, bool):
        raise TypeError(f"expected a number, found {x!r}")
    if isinstance(x, float):
        return (x, x) if math.isfinite(x) else _NAN
    q = Fraction(x)
    f = float(q)
    if Fraction(f) == q:
        return (f, f)
    return (f if Fraction(f) < q else _dn(f), f if Fraction(f) > q else _up(f))


def _undef(a):
    return a[0] != a[0] or a[1] != a[1]


def _sum_exact(a, b, s):
    # TwoSum (Knuth): the rounding error of s = a + b is exactly e
    if not math.isfinite(s):
        return False
    bb = s - a
    e = (a - (s - bb)) + (b - bb)
    return e == 0


def _add(a, b):
    if _undef(a) or _undef(b):
        return _NAN
    lo, hi = a[0] + b[0], a[1] + b[1]
    return (lo if _sum_exact(a[0], b[0], lo) else _dn(lo),
            hi if _sum_exact(a[1], b[1], hi) else _up(hi))


def _neg(a):
    return (-a[1], -a[0])


def _sub(a, b):
    return _add(a, _neg(b))


_SPLIT = 134217729.0                # 2**27 + 1 (Veltkamp)
_SMALL, _LARGE = 2.0 ** -450, 2.0 ** 450


def _split(a):
    c = _SPLIT * a
    hi = c - (c - a)
    return hi, a - hi


def _prod_exact(a, b, p):
    # Dekker's TwoProduct: the rounding error of p = a*b, exact while no
    # part over- or underflows (hence the range; outside it: not exact)
    if not (_SMALL < abs(a) < _LARGE and _SMALL < abs(b) < _LARGE):
        return False
    ah, al = _split(a)
    bh, bl = _split(b)
    return al * bl - (((p - ah * bh) - al * bh) - ah * bl) == 0


def _prod(x, y):
    if x == 0 or y == 0:
        return 0.0, True          # exact, whatever the other bound (values are finite)
    p = x * y
    return p, _prod_exact(x, y, p)


def _quot(x, y):
    if x == 0:
        return 0.0, True
    q = x / y
    # x/y = q exactly iff q*y = x exactly
    return q, q * y == x and _prod_exact(q, y, x)


def _mul(a, b):
    if _undef(a) or _undef(b):
        return _NAN
    ps = [_prod(x, y) for x in a for y in b]
    if any(p != p for p, _ in ps):
        return _NAN
    lo = min(p if ex else _dn(p) for p, ex in ps)
    hi = max(p if ex else _up(p) for p, ex in ps)
    return (lo, hi)


def _div(a, b):
    if _undef(a) or _undef(b) or b[0] <= 0 <= b[1]:
        return _NAN               # the divisor may be 0: undefined, unknown
    qs = [_quot(x, y) for x in a for y in b]
    if any(q != q for q, _ in qs):
        return _NAN
    return (min(q if ex else _dn(q) for q, ex in qs), max(q if ex else _up(q) for q, ex in qs))


def _pow(a, n):
    r = (1.0, 1.0)
    for _ in range(n):
        r = _mul(r, a)
    if n % 2 == 0 and not _undef(r):
        r = (max(r[0], 0.0), r[1])
    return r


def _abs(a):
    if _undef(a):
        return _NAN
    if a[0] >= 0:
        return a
    if a[1] <= 0:
        return _neg(a)
    return (0.0, max(-a[0], a[1]))


def _min(a, b):
    return _NAN if _undef(a) or _undef(b) else (min(a[0], b[0]), min(a[1], b[1]))


def _max(a, b):
    return _NAN if _undef(a) or _undef(b) else (max(a[0], b[0]), max(a[1], b[1]))


# comparisons: True, False, or None (unknown: the intervals overlap)
def _lt(a, b):
    if _undef(a) or _undef(b):
        return None
    return True if a[1] < b[0] else False if a[0] >= b[1] else None


def _le(a, b):
    if _undef(a) or _undef(b):
        return None
    return True if a[1] <= b[0] else False if a[0] > b[1] else None


def _gt(a, b):
    return _lt(b, a)


def _ge(a, b):
    return _le(b, a)


def _eq(a, b):
    if _undef(a) or _undef(b):
        return None
    if a[0] == a[1] == b[0] == b[1]:
        return True
    return False if a[1] < b[0] or b[1] < a[0] else None


def _not(p):
    return None if p is None else not p


def _ne(a, b):
    return _not(_eq(a, b))


def _and(p, q):
    if p is False or q is False:
        return False
    return True if p is True and q is True else None


def _or(p, q):
    return _not(_and(_not(p), _not(q)))


def _imp(p, q):
    return _or(_not(p), q)


def _equiv(p, q):
    return None if p is None or q is None else p == q
'''


def python_source(ctrl: Controller, source: str = "") -> str:
    """The Python monitor module of ``ctrl`` (standalone: math and fractions)."""
    em = _Emitter("py")
    funcs, calls = [], []
    for i, path in enumerate(ctrl.paths):
        lines, reads = _path_lines(em, path, ctrl, "    ")
        params = ", ".join([em.var(n) for n in sorted(reads)] +
                           [f"ch_{py_ident(x)}" for x in ctrl.choices])
        funcs.append(f"def _run{i}({params}):\n" + "\n".join(lines) + "\n")
        args = ", ".join([f"P[{n!r}]" for n in sorted(reads)] +
                         [f"C[{x!r}]" for x in ctrl.choices])
        calls.append(f"            or _run{i}({args})")
    consts = "\n".join(f"{name} = (float.fromhex({_hex(lo)!r}), float.fromhex({_hex(hi)!r}))"
                       for (lo, hi), name in em.consts.items())
    doc = _doc(ctrl, source, "py")
    return (f'"""{doc}"""\n' + _PY_RUNTIME + "\n\n" + consts + "\n\n\n" + "\n\n".join(funcs)
            + f"\n\nCHOICES = {tuple(ctrl.choices)!r}\nREADS = {tuple(ctrl.reads)!r}\n\n\n"
            "def monitor(pre, choice):\n"
            '    """True when the model\'s controller could have made ``choice`` from '
            '``pre``\n    (see the module docstring). Never True for a decision the '
            'exact guard\n    rejects; False also when a comparison is too close to '
            'call in doubles."""\n'
            "    P = {n: _point(pre[n]) for n in READS}\n"
            "    C = {n: _point(choice[n]) for n in CHOICES}\n"
            "    if any(_undef(v) for v in list(P.values()) + list(C.values())):\n"
            "        return False          # NaN or infinite input\n"
            "    return bool(False\n" + "\n".join(calls) + ")\n")


def _doc(ctrl: Controller, source: str, lang: str) -> str:
    prog = printer.program(ctrl.program)
    text = (f"Controller monitor of {ctrl.name!r}"
            + (f" ({source})" if source else "") + ".\n\n"
            "Generated by `python -m drillsmt monitor` (drillsmt/monitor.py); do not edit.\n"
            "monitor(pre, choice) is True when some run of the model's controller\n"
            "(the loop body before its ODE), with each `x := *` taking choice[x],\n"
            "passes every test and ends with every chosen variable at its chosen value\n"
            "(ModelPlex's controller monitor). `++` alternatives are tried in turn.\n\n"
            "Floating point: interval arithmetic, every bound rounded outward by one\n"
            "ulp; a test passes only when certainly true. So the monitor never accepts\n"
            "what the exact guard (in rationals) rejects; it may reject a decision\n"
            "within a few ulps of a guard's boundary, and rejects NaN/infinite inputs\n"
            "and tests whose divisor may be 0.\n\n"
            f"choice: {', '.join(ctrl.choices) or '(none)'}\n"
            f"pre needs: {', '.join(ctrl.reads)}\n"
            f"runs: {len(ctrl.paths)}\n"
            f"controller:\n  {prog}\n")
    if lang == "c":
        return text.replace("*/", "* /")
    return text.replace("\\", "\\\\").replace('"""', "'''")


_C_HELPERS = {
    "up": """static double dsm_up(double x)
{
    uint64_t b;
    if (x != x || x == HUGE_VAL) return x;
    if (x == 0.0) return 0x1p-1074;
    memcpy(&b, &x, sizeof b);
    if (x > 0) b += 1; else b -= 1;
    memcpy(&x, &b, sizeof x);
    return x;
}""",
    "dn": """static double dsm_dn(double x) { return -dsm_up(-x); }""",
    "undefined": """static int dsm_undefined(dsm_iv a) { return a.lo != a.lo || a.hi != a.hi; }""",
    "nan": """static dsm_iv dsm_nan(void) { dsm_iv r; r.lo = NAN; r.hi = NAN; return r; }""",
    "finite": """static int dsm_finite(double x) { return x - x == 0.0; }""",
    "point": """static dsm_iv dsm_point(double x) { dsm_iv r; r.lo = x; r.hi = x; return r; }""",
    "sum_exact": """static int dsm_sum_exact(double a, double b, double s)
{
    double bb, e;
    if (!(s - s == 0.0)) return 0;
    bb = s - a;
    e = (a - (s - bb)) + (b - bb);
    return e == 0.0;
}""",
    "prod_exact": """static int dsm_prod_exact(double a, double b, double p)
{
    /* Dekker's TwoProduct: the rounding error of p = a*b (exact while no part
       over- or underflows, hence the range; outside it: not exact) */
    double c, ah, al, bh, bl;
    double aa = a < 0 ? -a : a, ab = b < 0 ? -b : b;
    if (!(aa > 0x1p-450 && aa < 0x1p+450 && ab > 0x1p-450 && ab < 0x1p+450)) return 0;
    c = 134217729.0 * a; ah = c - (c - a); al = a - ah;
    c = 134217729.0 * b; bh = c - (c - b); bl = b - bh;
    return al * bl - (((p - ah * bh) - al * bh) - ah * bl) == 0.0;
}""",
    "add": """static dsm_iv dsm_add(dsm_iv a, dsm_iv b)
{
    dsm_iv r;
    double lo, hi;
    if (dsm_undefined(a) || dsm_undefined(b)) return dsm_nan();
    lo = a.lo + b.lo;
    hi = a.hi + b.hi;
    r.lo = dsm_sum_exact(a.lo, b.lo, lo) ? lo : dsm_dn(lo);
    r.hi = dsm_sum_exact(a.hi, b.hi, hi) ? hi : dsm_up(hi);
    return r;
}""",
    "neg": """static dsm_iv dsm_neg(dsm_iv a) { dsm_iv r; r.lo = -a.hi; r.hi = -a.lo; return r; }""",
    "sub": """static dsm_iv dsm_sub(dsm_iv a, dsm_iv b) { return dsm_add(a, dsm_neg(b)); }""",
    "mul": """static dsm_iv dsm_mul(dsm_iv a, dsm_iv b)
{
    double xs[2], ys[2], lo = HUGE_VAL, hi = -HUGE_VAL, p;
    dsm_iv r;
    int i, j;
    if (dsm_undefined(a) || dsm_undefined(b)) return dsm_nan();
    xs[0] = a.lo; xs[1] = a.hi; ys[0] = b.lo; ys[1] = b.hi;
    for (i = 0; i < 2; i++) {
        for (j = 0; j < 2; j++) {
            if (xs[i] == 0.0 || ys[j] == 0.0) {      /* exact */
                if (0.0 < lo) lo = 0.0;
                if (0.0 > hi) hi = 0.0;
                continue;
            }
            p = xs[i] * ys[j];
            if (p != p) return dsm_nan();
            if (dsm_prod_exact(xs[i], ys[j], p)) {
                if (p < lo) lo = p;
                if (p > hi) hi = p;
            } else {
                if (dsm_dn(p) < lo) lo = dsm_dn(p);
                if (dsm_up(p) > hi) hi = dsm_up(p);
            }
        }
    }
    r.lo = lo; r.hi = hi;
    return r;
}""",
    "div": """static dsm_iv dsm_div(dsm_iv a, dsm_iv b)
{
    double xs[2], ys[2], lo = HUGE_VAL, hi = -HUGE_VAL, q;
    dsm_iv r;
    int i, j;
    if (dsm_undefined(a) || dsm_undefined(b) || (b.lo <= 0.0 && 0.0 <= b.hi))
        return dsm_nan();                          /* the divisor may be 0 */
    xs[0] = a.lo; xs[1] = a.hi; ys[0] = b.lo; ys[1] = b.hi;
    for (i = 0; i < 2; i++) {
        for (j = 0; j < 2; j++) {
            if (xs[i] == 0.0) {
                if (0.0 < lo) lo = 0.0;
                if (0.0 > hi) hi = 0.0;
                continue;
            }
            q = xs[i] / ys[j];
            if (q != q) return dsm_nan();
            if (q * ys[j] == xs[i] && dsm_prod_exact(q, ys[j], xs[i])) {   /* x/y = q exactly */
                if (q < lo) lo = q;
                if (q > hi) hi = q;
            } else {
                if (dsm_dn(q) < lo) lo = dsm_dn(q);
                if (dsm_up(q) > hi) hi = dsm_up(q);
            }
        }
    }
    r.lo = lo; r.hi = hi;
    return r;
}""",
    "pow": """static dsm_iv dsm_pow(dsm_iv a, int n)
{
    dsm_iv r = dsm_point(1.0);
    int i;
    for (i = 0; i < n; i++) r = dsm_mul(r, a);
    if (n % 2 == 0 && !dsm_undefined(r) && r.lo < 0.0) r.lo = 0.0;
    return r;
}""",
    "abs": """static dsm_iv dsm_abs(dsm_iv a)
{
    dsm_iv r;
    if (dsm_undefined(a)) return dsm_nan();
    if (a.lo >= 0.0) return a;
    if (a.hi <= 0.0) return dsm_neg(a);
    r.lo = 0.0; r.hi = -a.lo > a.hi ? -a.lo : a.hi;
    return r;
}""",
    "min": """static dsm_iv dsm_min(dsm_iv a, dsm_iv b)
{
    dsm_iv r;
    if (dsm_undefined(a) || dsm_undefined(b)) return dsm_nan();
    r.lo = a.lo < b.lo ? a.lo : b.lo; r.hi = a.hi < b.hi ? a.hi : b.hi;
    return r;
}""",
    "max": """static dsm_iv dsm_max(dsm_iv a, dsm_iv b)
{
    dsm_iv r;
    if (dsm_undefined(a) || dsm_undefined(b)) return dsm_nan();
    r.lo = a.lo > b.lo ? a.lo : b.lo; r.hi = a.hi > b.hi ? a.hi : b.hi;
    return r;
}""",
    "lt": """static int dsm_lt(dsm_iv a, dsm_iv b)
{
    if (dsm_undefined(a) || dsm_undefined(b)) return DSM_UNKNOWN;
    return a.hi < b.lo ? DSM_TRUE : a.lo >= b.hi ? DSM_FALSE : DSM_UNKNOWN;
}""",
    "le": """static int dsm_le(dsm_iv a, dsm_iv b)
{
    if (dsm_undefined(a) || dsm_undefined(b)) return DSM_UNKNOWN;
    return a.hi <= b.lo ? DSM_TRUE : a.lo > b.hi ? DSM_FALSE : DSM_UNKNOWN;
}""",
    "gt": """static int dsm_gt(dsm_iv a, dsm_iv b) { return dsm_lt(b, a); }""",
    "ge": """static int dsm_ge(dsm_iv a, dsm_iv b) { return dsm_le(b, a); }""",
    "eq": """static int dsm_eq(dsm_iv a, dsm_iv b)
{
    if (dsm_undefined(a) || dsm_undefined(b)) return DSM_UNKNOWN;
    if (a.lo == a.hi && b.lo == b.hi && a.lo == b.lo) return DSM_TRUE;
    return (a.hi < b.lo || b.hi < a.lo) ? DSM_FALSE : DSM_UNKNOWN;
}""",
    "not": """static int dsm_not(int p) { return p == DSM_UNKNOWN ? DSM_UNKNOWN : !p; }""",
    "ne": """static int dsm_ne(dsm_iv a, dsm_iv b) { return dsm_not(dsm_eq(a, b)); }""",
    "and": """static int dsm_and(int p, int q)
{
    if (p == DSM_FALSE || q == DSM_FALSE) return DSM_FALSE;
    return (p == DSM_TRUE && q == DSM_TRUE) ? DSM_TRUE : DSM_UNKNOWN;
}""",
    "or": """static int dsm_or(int p, int q) { return dsm_not(dsm_and(dsm_not(p), dsm_not(q))); }""",
    "imp": """static int dsm_imp(int p, int q) { return dsm_or(dsm_not(p), q); }""",
    "equiv": """static int dsm_equiv(int p, int q)
{
    if (p == DSM_UNKNOWN || q == DSM_UNKNOWN) return DSM_UNKNOWN;
    return p == q;
}""",
}

_C_DEPS = {"dn": ["up"], "nan": [], "add": ["undefined", "nan", "sum_exact", "dn", "up"],
           "sub": ["add", "neg"], "mul": ["undefined", "nan", "dn", "up", "prod_exact"],
           "div": ["undefined", "nan", "dn", "up", "prod_exact"], "pow": ["mul", "point", "undefined"],
           "abs": ["undefined", "nan", "neg"], "min": ["undefined", "nan"],
           "max": ["undefined", "nan"], "lt": ["undefined"], "le": ["undefined"],
           "gt": ["lt"], "ge": ["le"], "eq": ["undefined"], "ne": ["eq", "not"],
           "or": ["and", "not"], "imp": ["or", "not"]}


def _c_helpers(used: set) -> str:
    need, todo = set(), list(used)
    while todo:
        h = todo.pop()
        if h not in need:
            need.add(h)
            todo += _C_DEPS.get(h, [])
    return "\n\n".join(_C_HELPERS[h] for h in _C_HELPERS if h in need)


def c_sources(ctrl: Controller, name: str, source: str = "") -> Tuple[str, str]:
    """(header, implementation) of the C99 monitor ``name``."""
    em = _Emitter("c")
    bodies = []
    for i, path in enumerate(ctrl.paths):
        lines, reads = _path_lines(em, path, ctrl, "    ")
        decl = []
        for n in sorted(reads):
            decl.append(f"    dsm_iv {em.var(n)} = dsm_point(pre->{c_ident(n)});")
        for n in _assigned(path):
            if n not in reads:
                decl.append(f"    dsm_iv {em.var(n)};")
        if reads:
            em.used.add("point")
        # a value set for the plant only (t := 0) is never read here
        lines[-1:-1] = [f"    (void){em.var(n)};" for n in _assigned(path)]
        bodies.append(f"static int dsm_run{i}(const {name}_pre *pre, const {name}_choice *choice)"
                      "\n{\n" + "\n".join(decl + lines) + "\n}")
    guard = name.upper() + "_H"
    fields = [c_ident(n) for n in ctrl.constants + ctrl.state_vars]
    pre_struct = "\n".join(f"    double {f};" for f in fields)
    ch_struct = "\n".join(f"    double {c_ident(x)};" for x in ctrl.choices) or \
        "    double unused_;     /* the controller chooses nothing */"
    doc = _doc(ctrl, source, "c").rstrip("\n").replace("\n", "\n * ")
    header = (f"/* {doc}\n */\n#ifndef {guard}\n#define {guard}\n\n"
              f"/* every constant and state variable of the model, before the controller runs */\n"
              f"typedef struct {{\n{pre_struct}\n}} {name}_pre;\n\n"
              f"/* the real controller's decision: each variable assigned with := * */\n"
              f"typedef struct {{\n{ch_struct}\n}} {name}_choice;\n\n"
              f"/* 1: the model's controller could have made this decision; 0: reject it */\n"
              f"int {name}(const {name}_pre *pre, const {name}_choice *choice);\n\n"
              f"#endif\n")
    consts = "\n".join(f"static const dsm_iv {k} = {{{_hex(lo)}, {_hex(hi)}}};  /* {lo!r} */"
                       for (lo, hi), k in em.consts.items())
    checks = [f"pre->{c_ident(n)}" for n in ctrl.reads] + \
        [f"choice->{c_ident(x)}" for x in ctrl.choices]
    finite = " || ".join(f"!dsm_finite({c})" for c in checks) or "0"
    if checks:
        em.used.add("finite")
    calls = "\n".join(f"    if (dsm_run{i}(pre, choice)) return 1;"
                      for i in range(len(ctrl.paths)))
    impl = (f"/* {name}.c: see {name}.h. Generated by `python -m drillsmt monitor`; "
            f"do not edit. */\n"
            "#include <float.h>\n"
            "#include <math.h>     /* HUGE_VAL, NAN (macros only: no libm needed) */\n"
            "#include <stdint.h>\n#include <string.h>\n"
            f'#include "{name}.h"\n\n'
            "/* the bounds are sound for IEEE doubles rounded to nearest, evaluated as\n"
            "   written: compile without -ffast-math and without FMA contraction\n"
            "   (-std=c99 implies -ffp-contract=off in GCC; else pass it) */\n"
            "#if FLT_EVAL_METHOD != 0\n#error \"the monitor needs double evaluation "
            "(FLT_EVAL_METHOD 0, e.g. SSE2)\"\n#endif\n\n"
            "typedef struct { double lo, hi; } dsm_iv;   /* [lo, hi] contains the exact value; "
            "NaN: undefined */\n"
            "#define DSM_FALSE 0\n#define DSM_TRUE 1\n#define DSM_UNKNOWN 2\n\n"
            + _c_helpers(em.used) + "\n\n" + consts + "\n\n" + "\n\n".join(bodies) + "\n\n"
            f"int {name}(const {name}_pre *pre, const {name}_choice *choice)\n{{\n"
            f"    if ({finite}) return 0;     /* NaN or infinite input */\n"
            f"{calls}\n    return 0;\n}}\n")
    return header, impl


def generate(model, lang: str, name: str, source: str = "") -> Dict[str, str]:
    """{file name: text} of the monitor of ``model`` in ``lang`` (py | c)."""
    ctrl = controller(model)
    if lang in ("py", "python"):
        return {name + ".py": python_source(ctrl, source)}
    if lang == "c":
        h, c = c_sources(ctrl, name, source)
        return {name + ".h": h, name + ".c": c}
    raise MonitorError(f"unknown language {lang!r} (python or c)")
