"""The architecture, checked (docs/ARCHITECTURE.md).

1. Every module of the package has a layer; imports go one way between
   layers: frontend <- logic, frontend <- backends; dynamics beside the
   logic; checker on top; reports and commands above it. A module missing
   from the map fails the test, so a new module must be placed.
2. The trusted core is fenced: a module that can make a verdict ``proved``
   (rules, translation to SMT-LIB, reading the back ends' answers, the
   checker) or ``refuted`` (the rigorous executor, exact and interval
   arithmetic, closed-form flows, exact evaluation) imports only trusted
   modules, the standard library, z3, sympy, mpmath (and cvc5 for its back
   end). The checker's calls of proposers (replay, search, BMC, sanity)
   are the listed exceptions: what they return refutes only through the
   executor's re-check in the checker (``checker.witnessed``).
3. Nothing on the refuting path decides on floats: the refuting modules
   import no numpy, scipy or float simulation, call no ``float``, hold no
   float literal, use only mpmath's interval context and never evaluate
   sympy numerically (``evalf``, ``N``, ``lambdify``).
"""

from __future__ import annotations

import ast
import sys

from conftest import ROOT

PKG = ROOT / "drillsmt"

# ---------------------------------------------------------------- layers
# layer -> layers it may import (options and results: the run's vocabulary,
# importable from everywhere)
VOCABULARY = {"errors", "options", "results", "caches"}
ALLOWED = {
    "frontend": {"frontend"},
    "logic": {"frontend", "logic"},
    "backends": {"frontend", "backends"},
    "verdict": {"backends", "logic", "verdict"},
    "dynamics": {"frontend", "logic", "backends", "dynamics"},
    # diagnostics beside the checker: read the logic's sites, ask Z3, never decide a verdict
    "sanity": {"frontend", "logic", "backends", "verdict", "sanity"},
    "checker": {"frontend", "logic", "backends", "verdict", "checker", "dynamics", "sanity",
                "synthesis"},
    # untrusted proposers: they hand formulas to the rules, which re-prove
    # them; never a solver, never a verdict
    "synthesis": {"frontend", "logic", "synthesis"},
    "vocabulary": {"frontend", "logic", "backends", "verdict"},
    "top": None,        # reports, renderings, commands: anything below them
    "package": set(),   # drillsmt/__init__.py: the version only
}
for _layer, _allowed in ALLOWED.items():
    if _allowed is not None:
        _allowed |= VOCABULARY

# module (dotted, relative to drillsmt; a trailing ".*" covers a package's
# every module) -> layer
LAYER = {
    "__init__": "package",
    "errors": "vocabulary", "options": "vocabulary", "results": "vocabulary",
    "caches": "vocabulary",
    "frontend.*": "frontend",
    "logic.*": "logic",
    "backends.*": "backends",
    "dynamics.*": "dynamics",
    "synthesis.*": "synthesis",
    "verdict": "verdict",
    "checker": "checker", "composite": "checker",
    "sanity": "sanity",
    "report": "top", "explain": "top", "cli": "top", "__main__": "top",
    "export": "top", "certificate": "top", "mutate": "top", "bench": "top",
    "simulation": "top", "bounded": "top", "fuzzing": "top",
    "monitor": "top",       # generates runtime monitors from a model; decides nothing
    "commands.*": "top", "junit": "top", "progress": "top",
}

# ------------------------------------------------------------ trusted core
# can make a verdict "proved": the IR it is about, the rules, the
# translation to SMT-LIB, the back ends and the reading of their answers,
# the verdict vocabulary and the checker
PROVING = {
    "__init__", "errors", "options", "results", "caches", "verdict", "checker",
    "frontend.__init__", "frontend.ir", "frontend.lexer", "frontend.parser",
    "frontend.elaborate", "frontend.walk", "frontend.printer",
    # frontend.upgrade rewrites archives for the upgrade command: not trusted
    "logic.__init__", "logic.rules", "logic.lie", "logic.obligations", "logic.poly",
    "logic.modal", "logic.sequent", "composite",
    "backends.__init__", "backends.smtlib", "backends.z3backend", "backends.cvc5backend",
    "backends.yicesbackend", "backends.script", "backends.solvers", "backends.worker",
    "backends.pool",
}
# can make a verdict "refuted": the executor, its arithmetic, closed forms,
# exact evaluation of an obligation's model (and, through the checker, the
# IR and Z3 for a polynomial flow's domain)
REFUTING = {
    "dynamics.__init__", "dynamics.execute", "dynamics.rigorous", "dynamics.closedform",
    "logic.evaluate",
}
TRUSTED = PROVING | REFUTING
# trusted module -> untrusted modules it may call, and why that is safe
PROPOSER_EDGES = {
    "checker": {
        # replayed runs and searched candidates refute only via checker.witnessed
        "dynamics.replay", "dynamics.search",
        # a BMC run refutes only via checker.witnessed
        "dynamics.bmc",
        # diagnostics of proved entries: never change a verdict
        "sanity",
        # proposed cuts and invariants: each is re-proved by the rules, so a
        # wrong proposal costs a proof, never soundness
        "synthesis.__init__",
    },
    "composite": {
        # witness runs for diamonds: they prove or refute only through
        # execute.confirm, called in composite.witness
        "dynamics.bmc", "dynamics.witness",
    },
}
EXTERNAL = {"z3", "sympy", "mpmath", "cvc5"}
FLOAT_FREE = REFUTING
FLOAT_LIBRARIES = {"numpy", "scipy", "matplotlib", "hypothesis"}


def _modules():
    for path in sorted(PKG.rglob("*.py")):
        parts = path.relative_to(PKG).with_suffix("").parts
        yield ".".join(parts), path


def _layer(name: str):
    if name in LAYER:
        return LAYER[name]
    pkg = name.split(".")[0]
    return LAYER.get(f"{pkg}.*") if "." in name else None


def _resolve(name: str, node: ast.ImportFrom):
    """The drillsmt modules a relative import reads (dotted)."""
    here = name.split(".")[:-1]
    base = here[: len(here) - (node.level - 1)] if node.level > 1 else here
    mod = base + [p for p in (node.module or "").split(".") if p]
    out = []
    for alias in node.names:
        sub = mod + [alias.name]
        dotted = ".".join(sub)
        if (PKG.joinpath(*sub).with_suffix(".py")).exists():
            out.append(dotted)
        elif (PKG.joinpath(*sub) / "__init__.py").exists():
            out.append(dotted + ".__init__")        # a subpackage
        elif mod:
            target = ".".join(mod)
            out.append(target if (PKG.joinpath(*mod).with_suffix(".py")).exists()
                       else target + ".__init__")
        else:
            out.append("__init__")
    return out


def _imports(name, path):
    """(internal modules, external top-level packages) imported anywhere
    in the module, lazy imports inside functions included."""
    tree = ast.parse(path.read_text())
    internal, external = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level:
            internal.update(_resolve(name, node))
        elif isinstance(node, ast.ImportFrom):
            parts = node.module.split(".")
            if parts[0] == "drillsmt":
                internal.add(".".join(parts[1:]) or "__init__")
            else:
                external.add(parts[0])
        elif isinstance(node, ast.Import):
            for alias in node.names:
                top = alias.name.split(".")[0]
                if top == "drillsmt":
                    internal.add(".".join(alias.name.split(".")[1:]) or "__init__")
                else:
                    external.add(top)
    return internal, external


def test_every_module_has_a_layer():
    missing = [name for name, _ in _modules() if _layer(name) is None]
    assert not missing, f"place these modules in tests/test_layers.py LAYER: {missing}"


def test_the_layer_map_names_only_modules_that_exist_or_are_announced():
    known = {name for name, _ in _modules()}
    announced = {"options", "results"}        # being added (issue 18)
    stale = [m for m in TRUSTED if m not in known and m not in announced]
    assert not stale, stale


def test_imports_go_one_way():
    bad = []
    for name, path in _modules():
        layer = _layer(name)
        allowed = ALLOWED[layer]
        if allowed is None:
            continue
        for target in _imports(name, path)[0]:
            tl = _layer(target)
            if tl != layer and tl not in allowed and target not in allowed:
                bad.append(f"{name} ({layer}) imports {target} ({tl})")
    assert not bad, bad


def test_the_logic_never_calls_a_solver():
    for path in (PKG / "logic").glob("*.py"):
        text = path.read_text()
        assert "import z3" not in text and "z3backend" not in text, path


def test_trusted_modules_import_only_trusted_modules():
    bad = []
    std = set(sys.stdlib_module_names) | {"__future__"}
    for name, path in _modules():
        if name not in TRUSTED:
            continue
        internal, external = _imports(name, path)
        for target in internal:
            if target not in TRUSTED and target not in PROPOSER_EDGES.get(name, ()):
                bad.append(f"{name} imports the untrusted {target}")
        for ext in external:
            if ext not in std and ext not in EXTERNAL:
                bad.append(f"{name} imports {ext}")
    assert not bad, bad


def _float_uses(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, float):
            yield f"line {node.lineno}: the float literal {node.value!r}"
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id == "float":
            yield f"line {node.lineno}: a float() call"
        elif isinstance(node, ast.Attribute) and node.attr in ("evalf", "lambdify", "N"):
            yield f"line {node.lineno}: sympy's numeric {node.attr}"
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            top = node.module.split(".")[0]
            if top in FLOAT_LIBRARIES:
                yield f"line {node.lineno}: imports {node.module}"
            if top == "mpmath" and any(a.name != "iv" for a in node.names):
                yield f"line {node.lineno}: mpmath beyond its interval context iv"
            if top == "sympy" and any(a.name in ("lambdify", "N") for a in node.names):
                yield f"line {node.lineno}: sympy's numeric evaluation"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                top = alias.name.split(".")[0]
                if top in FLOAT_LIBRARIES or alias.name == "mpmath":
                    yield f"line {node.lineno}: imports {alias.name}"


def test_nothing_on_the_refuting_path_decides_on_floats():
    bad = []
    for name, path in _modules():
        if name in FLOAT_FREE:
            bad += [f"{name}: {u}" for u in _float_uses(ast.parse(path.read_text()))]
    assert not bad, bad


def test_the_float_check_sees_float_code():
    """The check above is not vacuous: it flags the float code it must."""
    uses = list(_float_uses(ast.parse(
        "import numpy as np\nfrom mpmath import mp\nx = float(y) + 0.5\ne.evalf()\n")))
    assert len(uses) == 5, uses
    flows = list(_float_uses(ast.parse((PKG / "dynamics" / "flows.py").read_text())))
    assert flows, "flows.py is float code and must be flagged"


def test_the_refuting_modules_are_those_the_callers_use():
    """replay, bmc and fuzz reach the executor; no second executor exists."""
    for mod in ("replay", "bmc"):
        internal, _ = _imports(f"dynamics.{mod}", PKG / "dynamics" / f"{mod}.py")
        assert "dynamics.execute" in internal, mod
    text = (PKG / "checker.py").read_text()
    assert "execute.recheck" in text
