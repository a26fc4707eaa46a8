"""cvc5 back end (optional; PyPI package ``cvc5``): a second opinion on the
same validity queries, through cvc5's Python API and its SMT-LIB parser.

The query is the very text of ``script.build`` (the one SMT-LIB export
writes), so that cvc5 answers the question Z3 answers. cvc5 is told the
logic (QF_NRA where possible: under ALL it uses incremental linearisation,
which can run forever on ``x*x = 2``), a fixed seed and ``tlimit-per`` for
the time limit; that limit is soft like Z3's, so the checker runs it under
the same hard watchdog (``worker``).

Seeds and options of cvc5 are set here, and only here. This module must
never report "valid" for anything but cvc5's literal ``unsat``.
"""

from __future__ import annotations

import time

from . import script
from ..results import Query, SolverResult

SEED = 0

_cvc5 = None
_LOADED: dict = {}


def _load():
    """Import cvc5 on first use (``check`` with Z3 never pays for it, nor
    does a portfolio in which cvc5 is never asked)."""
    global _cvc5
    if not _LOADED:
        try:
            import cvc5
            _cvc5 = cvc5
            _LOADED.update(version=getattr(cvc5, "__version__", "?"), missing="")
        except ImportError as e:      # optional: the registry says so, nothing crashes
            _LOADED.update(version="", missing=f"cvc5 is not installed (pip install cvc5): {e}")
    return _cvc5


def missing() -> str:
    """Why cvc5 cannot run here ("" if it can). Before the first query
    this only looks for the package (importing it takes about 0.1 s); an
    installed package that fails to import is said then, as the reason of
    each "unknown"."""
    if not _LOADED:
        import importlib.util
        try:
            found = importlib.util.find_spec("cvc5") is not None
        except (ImportError, ValueError):
            found = False
        if found:
            return ""
    _load()
    return _LOADED["missing"]


def version() -> str:
    _load()
    return _LOADED["version"]


def solve(q: Query, timeout_s: float) -> SolverResult:
    _load()
    if missing():
        return SolverResult("unknown", 0.0, f"unsupported: {missing()}", solver="cvc5")
    NAME = f"cvc5 {version()}"
    t0 = time.perf_counter()
    text, consts, divisors = script.build(q, [])
    tm = _cvc5.TermManager()
    s = _cvc5.Solver(tm)
    s.setOption("produce-models", "true")
    s.setOption("seed", str(SEED))
    s.setOption("tlimit-per", str(max(1, int(timeout_s * 1000))))
    sm = _cvc5.SymbolManager(tm)
    p = _cvc5.InputParser(s, sm)
    p.setStringInput(_cvc5.InputLanguage.SMT_LIB_2_6, text, "drillsmt")
    outputs = []
    try:
        while True:
            cmd = p.nextCommand()
            if cmd.isNull():
                break
            outputs.append(cmd.invoke(s, sm))
            if outputs[-1].strip() in ("unknown", "unsat"):
                break             # no get-value after unsat/unknown
    except RuntimeError as e:     # cvc5 rejects the input or an option
        return SolverResult("unknown", time.perf_counter() - t0, f"cvc5: {e}", solver=NAME)
    answers = [o.strip() for o in outputs if o.strip()]
    answer = answers[0] if answers else ""
    reason = ""
    if answer == "unknown":
        reason = "timeout" if time.perf_counter() - t0 >= timeout_s * 0.9 else "incomplete"
    return script.result(answer, answers[1] if len(answers) > 1 else "", consts, divisors,
                         time.perf_counter() - t0, q, NAME, reason)
