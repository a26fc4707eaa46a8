"""Declaration rules and definition expansion: parsed ``Entry`` -> ``Model``.

After parsing, an entry's Problem still refers to Definitions by name. This
module checks every use against the declarations (undeclared symbols, wrong
arities, assignments to constants, redeclarations, primes where none may
stand) and expands functions, predicates and HP programs with bodies, so the
logic sees one closed formula over program variables, uninterpreted
constants, uninterpreted functions/predicates and a few built-in functions.

It must never decide anything about validity.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Dict, FrozenSet, Tuple

from ..errors import KyxSemanticError, Unsupported
from . import ir
from . import printer
from .walk import (dl_free_vars, free_symbols, has_modality, map_term, nodes, substitute,
                   term_symbols)

# The interpreted functions of KeYmaera X's kyx.math library, usable without
# an import (name -> arity). KeYmaera X 5 defines exactly these in
# keymaerax-webui/src/main/resources/kyx/math.kyx (InterpretedSymbols.preshipped);
# 4.x interpreted abs, min, max, later exp, sin, cos, e, pi as well.
BUILTINS = {"abs": 1, "min": 2, "max": 2, "exp": 1, "sin": 1, "cos": 1, "tan": 1,
            "sqrt": 1, "div": 2, "e": 0, "pi": 0, "tanh": 1, "arcsin": 1, "arctan": 1}

# Symbols KeYmaera X has interpreted since 4.x (InterpretedSymbols absF, minF,
# maxF, expF, sinF, cosF): a definition of one with a body, or by an ODE, is
# "Re-definition of interpreted symbol ... not allowed" there, and an error here.
# The later kyx.math names may be defined by an archive, and its definition
# shadows the library's: KeYmaera X ships examples/implicitdefinitions.kyx,
# which defines tan, arctan and tanh itself, and archives that declare a
# constant e or pi of their own (``R e().`` ... ``e() = 1``).
_FIXED_BUILTINS = frozenset({"abs", "min", "max", "exp", "sin", "cos"})


@dataclass(frozen=True)
class Model:
    """An entry with its definitions expanded and its symbols classified."""
    file: str
    entry: ir.Entry
    problem: ir.Formula
    state_vars: FrozenSet[str]
    constants: FrozenSet[str]
    functions: Dict[str, int] = field(default_factory=dict)     # uninterpreted + builtins used
    predicates: Dict[str, int] = field(default_factory=dict)    # uninterpreted
    names: FrozenSet[str] = frozenset()                         # every identifier, for fresh names

    @property
    def name(self) -> str:
        return self.entry.name


class _Elaborator:
    def __init__(self, file: str, lines, entry: ir.Entry, shared: Tuple[ir.Decl, ...]):
        self.file, self.lines, self.entry = file, lines, entry
        self.state = {}
        self.funcs: Dict[str, ir.FuncDecl] = {}
        self.preds: Dict[str, ir.PredDecl] = {}
        self.progs: Dict[str, ir.ProgramDecl] = {}
        self.used_funcs: Dict[str, int] = {}
        self.used_preds: Dict[str, int] = {}
        self.constants = set()
        self.shared = {}                 # name -> its SharedDefinitions declaration
        self._shared_decls = tuple(shared)
        for d in tuple(shared) + tuple(entry.definitions):
            if isinstance(d, ir.Import) or _declares_builtin(d):
                continue
            self._check_builtin_definition(d)
            if isinstance(d, ir.ImplicitDecl):      # ODE-defined: a use is unsupported
                for name in d.names:
                    self._declare(name, d)
                    self.funcs[name] = d
                continue
            self._declare(d.name, d)
            if any(d is s for s in shared):
                self.shared[d.name] = d
            table = {ir.FuncDecl: self.funcs, ir.PredDecl: self.preds,
                     ir.ProgramDecl: self.progs}[type(d)]
            table[d.name] = d
        for v in entry.program_variables:
            self._declare(v.name, v)
            self.state[v.name] = v

    def _check_builtin_definition(self, d):
        """A definition or declaration of a kyx.math name that is not the
        library's own declaration (``_declares_builtin``): an error where
        KeYmaera X gives one (a fixed symbol redefined, a predicate, a wrong
        signature), else the archive's own symbol, shadowing the library's."""
        names = d.names if isinstance(d, ir.ImplicitDecl) else (getattr(d, "name", None),)
        for name in names:
            if name not in BUILTINS:
                continue
            arity = BUILTINS[name]
            sig = f"Real {name}({', '.join(['Real'] * arity)})"
            if isinstance(d, ir.PredDecl):
                raise self.err(d, f"a name that is not a built-in function ('{name}' is "
                                  f"kyx.math's {sig})", f"'{name}' declared as a predicate")
            if name in _FIXED_BUILTINS and (isinstance(d, ir.ImplicitDecl) or
                                            d.body is not None):
                raise self.err(d, "a name that is not a built-in function",
                               f"'{name}' (built into kyx.math)",
                               f"KeYmaera X does not allow redefining the interpreted symbol "
                               f"'{name}' either; declare it as {sig} or use another name")
            if isinstance(d, ir.FuncDecl) and d.body is None and arity > 0:
                # a declaration is the library's symbol or nothing: read as an
                # uninterpreted function it could give a wrong refutation
                raise self.err(d, f"the signature of kyx.math's {sig}",
                               f"'{name}' declared with {len(d.params or ())} argument(s)",
                               f"KeYmaera X rejects a built-in declared with another "
                               f"signature too; write {sig}")

    # ------------------------------------------------------------ errors
    def err(self, node, expected: str, found: str, hint: str = "") -> KyxSemanticError:
        pos = getattr(node, "pos", None) or self.entry.pos
        line, col = (pos.line, pos.col) if pos else (1, 1)
        src = self.lines[line - 1] if 0 < line <= len(self.lines) else ""
        return KyxSemanticError(self.file, line, col, expected, found, src.rstrip("\r"), hint)

    def _declare(self, name: str, d):
        if name in getattr(self, "shared", {}) and not any(d is s for s in self._shared_decls):
            # as KeYmaera X 4.x: an entry may not redeclare a shared symbol
            # (shadowing it silently would change what the shared ones mean)
            p = self.shared[name].pos
            at = f" at {p.line}:{p.col}" if p else ""
            raise self.err(d, "a name not declared in SharedDefinitions",
                           f"'{name}' (declared in SharedDefinitions{at})")
        for table in (getattr(self, "state", {}), self.funcs, self.preds, self.progs):
            if name in table:
                raise self.err(d, "a new name", f"'{name}' declared twice")

    # ------------------------------------------------------------- terms
    # ``taboo`` (name -> what binds it) are the variables bound at this
    # place: by a quantifier around it, or by an assignment or ODE before it
    # in the program it stands in (KeYmaera X's USubstOne: Forall/Exists add
    # their variables; Assign(x, e) substitutes into e, then adds x; an ODE
    # adds its variables for its right-hand sides and domain; a loop adds
    # everything its body binds, for the body too; a choice the union of
    # its branches). A definition is expanded where it is used only if its
    # body reads none of them (the substitution is admissible); otherwise
    # KeYmaera X rejects the archive, and so does drillsmt.
    def term(self, t: ir.Term, bound: FrozenSet[str], stack=(), taboo=None) -> ir.Term:
        taboo = _NONE if taboo is None else taboo
        if isinstance(t, ir.Number):
            return t
        if isinstance(t, ir.Var):
            if t.name in bound or t.name in self.state:
                return t
            d = self.funcs.get(t.name)
            if isinstance(d, ir.ImplicitDecl):
                raise Unsupported(f"function '{t.name}' defined by an ODE (implicit)")
            if d is not None and not d.params:
                return self._constant(d, t, stack, taboo)
            if d is not None:
                raise self.err(t, f"arguments for function '{t.name}'", f"'{t.name}' alone")
            hint = (f"kyx.math's constant is written {t.name}()"
                    if BUILTINS.get(t.name) == 0 else "")
            raise self.err(t, "a declared symbol", f"'{t.name}' (not declared in Definitions "
                                                   f"or ProgramVariables)", hint)
        if isinstance(t, ir.FuncApp):
            args = tuple(self.term(a, bound, stack, taboo) for a in t.args)
            d = self.funcs.get(t.name)
            if isinstance(d, ir.ImplicitDecl):
                raise Unsupported(f"function '{t.name}' defined by an ODE (implicit)")
            if d is None:
                if t.name in BUILTINS and t.name not in self.state:
                    if len(args) != BUILTINS[t.name]:
                        raise self.err(t, f"{BUILTINS[t.name]} argument(s) for '{t.name}'",
                                       f"{len(args)}")
                    return self._builtin(t, args)
                if t.name in self.state and not args:
                    return ir.Var(t.name, t.pos)
                raise self.err(t, "a declared function", f"'{t.name}' (not declared)")
            arity = len(d.params or ())
            if len(args) != arity:
                raise self.err(t, f"{arity} argument(s) for '{t.name}'", f"{len(args)}")
            if arity == 0:
                return self._constant(d, t, stack, taboo)
            if d.body is None:
                self.used_funcs[t.name] = arity
                return replace(t, args=args)
            if t.name in stack:
                raise self.err(t, "a non-recursive definition", f"'{t.name}' used in itself")
            raw, holders = _hold_params(d)
            body = self.term(raw, frozenset(holders.values()), stack + (t.name,), taboo)
            self._admissible(t, d, body, taboo, holders)
            return substitute(body, {holders[p.name]: a for p, a in zip(d.params, args)})
        if isinstance(t, ir.Neg):
            return replace(t, arg=self.term(t.arg, bound, stack, taboo))
        if isinstance(t, ir.BinOp):
            return replace(t, left=self.term(t.left, bound, stack, taboo),
                           right=self.term(t.right, bound, stack, taboo))
        if isinstance(t, ir.Old):
            return replace(t, arg=self.term(t.arg, bound, stack, taboo))
        if isinstance(t, ir.Differential):
            # USubstOne: inside a differential every variable is taboo
            return replace(t, arg=self.term(t.arg, bound, stack, _EVERY))
        raise TypeError(t)

    def _builtin(self, t: ir.FuncApp, args) -> ir.Term:
        """A use of a kyx.math function. Those math.kyx defines by a term
        are expanded as KeYmaera X expands definitions: ``div(x,y)`` is
        ``x/y`` (``y != 0`` becomes the division's side condition) and
        ``sqrt(x)`` is ``x^(1/2)``, the non-negative root (``x >= 0`` its
        side condition; math.kyx's comment calls it "the unique number whose
        square is the non-negative input"), ``e()`` is ``exp(1)``. The others
        stay applications; the back ends know what they may assume of them."""
        if t.name == "div":
            return ir.BinOp("/", args[0], args[1], t.pos)
        if t.name == "sqrt":
            return ir.BinOp("^", args[0], ir.Number(Fraction(1, 2), t.pos), t.pos)
        if t.name == "e":
            self.used_funcs["exp"] = 1
            return ir.FuncApp("exp", (ir.Number(Fraction(1), t.pos),), t.pos)
        self.used_funcs[t.name] = len(args)
        return replace(t, args=args)

    def _constant(self, d: ir.FuncDecl, use, stack, taboo) -> ir.Term:
        if d.body is None:
            self.constants.add(d.name)
            return ir.Var(d.name, use.pos)
        if d.name in stack:
            raise self.err(use, "a non-recursive definition", f"'{d.name}' used in itself")
        body = self.term(d.body, frozenset(), stack + (d.name,), taboo)
        self._admissible(use, d, body, taboo, {})
        return body

    def _admissible(self, use, d, expanded, taboo, holders):
        """Refuse to expand definition ``d`` at ``use`` if its body (fully
        expanded: what it reads through other definitions counts) reads a
        variable bound there. KeYmaera X raises a substitution clash there
        (``Definition f() as ... must declare arguments {x}``): reading the
        variable's value at the use and reading it where the definition
        stands are different formulas, and it picks neither."""
        if not taboo:
            return
        reads = dl_free_vars(expanded, frozenset(self.state)) - set(holders.values())
        reads -= set(self.funcs) | set(self.preds)     # constants are never bound
        every = taboo.get(_ALL)
        clash = sorted(x for x in reads if x in taboo or every is not None)
        if not clash:
            return
        x = clash[0]
        binder = taboo.get(x) or every
        params = ", ".join(p.name for p in d.params or ())
        shown = f"{d.name}({params})"
        body = printer.formula(d.body) if isinstance(d, ir.PredDecl) else printer.term(d.body)
        kind = "program variable" if x in self.state else "variable"
        raise self.err(use, "a definition that reads no variable bound where it is used",
                       f"'{shown}' reading {kind} '{x}', bound here by {binder}",
                       f"KeYmaera X rejects this too (inadmissible substitution: Definition "
                       f"{shown} as {body} must declare arguments {{{', '.join(clash)}}}); "
                       f"pass the value as an argument of '{d.name}'")

    def _hold_params_modal(self, d):
        """``_hold_params`` for a predicate whose body has a modality: its
        parameters renamed everywhere (none may be bound in the body)."""
        holders = {p.name: f"{p.name}#{d.name}" for p in d.params or ()}
        for n in nodes(d.body):
            bound = (n.vars if isinstance(n, (ir.Forall, ir.Exists))
                     else (n.var,) if isinstance(n, (ir.Assign, ir.AssignAny))
                     else tuple(x for x, _ in n.eqs) if isinstance(n, ir.ODE) else ())
            for x in bound:
                if x in holders:
                    raise Unsupported(f"predicate '{d.name}' whose parameter '{x}' is bound "
                                      f"in its definition")

        def ren(t):
            return ir.Var(holders[t.name], t.pos) if isinstance(t, ir.Var) and \
                t.name in holders else None
        return _map_terms(d.body, lambda t: map_term(t, ren)), holders

    def _instantiate(self, node, actual: Dict[str, ir.Term], taboo, use, d):
        """Placeholders -> arguments in an expanded body with programs,
        refusing (KeYmaera X: a substitution clash) where a binder of the
        body between its start and the placeholder would capture a variable
        the argument reads. ``taboo`` as in ``term``, from the body's start."""
        consts = set(self.funcs) | set(self.preds)

        def leaf(taboo):
            def f(t):
                if isinstance(t, ir.Var) and t.name in actual:
                    arg = actual[t.name]
                    reads = term_symbols(arg) - consts
                    every = taboo.get(_ALL)
                    clash = sorted(x for x in reads if x in taboo or every is not None)
                    if clash:
                        raise self.err(use, "arguments that the definition's body does not "
                                            "capture",
                                       f"the argument '{printer.term(arg)}' of '{d.name}' "
                                       f"reading '{clash[0]}', which "
                                       f"{taboo.get(clash[0]) or every} in the body of "
                                       f"'{d.name}' binds",
                                       "KeYmaera X rejects this too (inadmissible "
                                       "substitution); rename the variable in the definition")
                    return arg
                return None
            return f

        def term(t, taboo):
            return map_term(t, leaf(taboo))

        def formula(g, taboo):
            if isinstance(g, (ir.TrueF, ir.FalseF)):
                return g
            if isinstance(g, ir.Cmp):
                return replace(g, left=term(g.left, taboo), right=term(g.right, taboo))
            if isinstance(g, ir.PredApp):
                return replace(g, args=tuple(term(a, taboo) for a in g.args))
            if isinstance(g, ir.Not):
                return replace(g, arg=formula(g.arg, taboo))
            if isinstance(g, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
                return replace(g, left=formula(g.left, taboo), right=formula(g.right, taboo))
            if isinstance(g, (ir.Forall, ir.Exists)):
                return replace(g, body=formula(g.body, _bind(taboo, g.vars, "a quantifier")))
            if isinstance(g, (ir.Box, ir.Diamond)):
                a, after = program(g.program, taboo)
                return replace(g, program=a, body=formula(g.body, after))
            raise TypeError(g)

        def program(a, taboo):
            if isinstance(a, ir.Assign):
                return (replace(a, term=term(a.term, taboo)),
                        _bind(taboo, (a.var,), f"the assignment {a.var} := ...{_at(a)}"))
            if isinstance(a, ir.AssignAny):
                return a, _bind(taboo, (a.var,), f"the assignment {a.var} := *{_at(a)}")
            if isinstance(a, ir.Test):
                return replace(a, cond=formula(a.cond, taboo)), taboo
            if isinstance(a, ir.Seq):
                first, mid = program(a.first, taboo)
                second, after = program(a.second, mid)
                return replace(a, first=first, second=second), after
            if isinstance(a, ir.Choice):
                left, v = program(a.left, taboo)
                right, w = program(a.right, taboo)
                return replace(a, left=left, right=right), {**w, **v}
            if isinstance(a, ir.Loop):
                inner = _bind(taboo, sorted(self._writes(a.body)), f"the loop{_at(a)}")
                body, _ = program(a.body, inner)
                return replace(a, body=body, invariants=tuple(formula(j, _NONE)
                                                              for j in a.invariants)), inner
            if isinstance(a, ir.ODE):
                inner = _bind(taboo, [x for x, _ in a.eqs], f"the ODE{_at(a)}")
                return (replace(a, eqs=tuple((x, term(e, inner)) for x, e in a.eqs),
                                domain=None if a.domain is None else formula(a.domain, inner),
                                invariants=tuple(formula(c, _NONE) for c in a.invariants)),
                        inner)
            if isinstance(a, ir.Dual):
                inner, after = program(a.program, taboo)
                return replace(a, program=inner), after
            if isinstance(a, ir.ProgramConst):
                return a, {**taboo, _ALL: f"the program '{a.name}'"}
            raise TypeError(a)

        return formula(node, taboo)

    # ---------------------------------------------------------- formulas
    def formula(self, f: ir.Formula, bound: FrozenSet[str] = frozenset(), stack=(), taboo=None):
        taboo = _NONE if taboo is None else taboo
        if isinstance(f, (ir.TrueF, ir.FalseF)):
            return f
        if isinstance(f, ir.Cmp):
            return replace(f, left=self.term(f.left, bound, stack, taboo),
                           right=self.term(f.right, bound, stack, taboo))
        if isinstance(f, ir.PredApp):
            args = tuple(self.term(a, bound, stack, taboo) for a in f.args)
            d = self.preds.get(f.name)
            if d is None and (f.name in self.state or f.name in self.funcs):
                raise self.err(f, "a formula", f"'{f.name}', a real-valued symbol (a "
                                               f"comparison is missing)")
            if d is None:
                raise self.err(f, "a declared predicate", f"'{f.name}' (not declared)")
            arity = len(d.params or ())
            if len(args) != arity:
                raise self.err(f, f"{arity} argument(s) for '{f.name}'", f"{len(args)}")
            if d.body is None:
                self.used_preds[f.name] = arity
                return replace(f, args=args)
            if f.name in stack:
                raise self.err(f, "a non-recursive definition", f"'{f.name}' used in itself")
            modal = bool(d.params) and has_modality(d.body)
            if modal:
                raw, holders = self._hold_params_modal(d)
            else:
                raw, holders = _hold_params(d)
            body = self.formula(raw, frozenset(holders.values()), stack + (f.name,), taboo)
            self._admissible(f, d, body, taboo, holders)
            actual = {holders[p.name]: a for p, a in zip(d.params or (), args)}
            if modal:
                # programs cannot be renamed around an argument: as in
                # KeYmaera X, an argument that the body's binders would
                # capture is an inadmissible substitution
                return self._instantiate(body, actual, _NONE, f, d)
            return substitute(body, actual)
        if isinstance(f, ir.Not):
            return replace(f, arg=self.formula(f.arg, bound, stack, taboo))
        if isinstance(f, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
            return replace(f, left=self.formula(f.left, bound, stack, taboo),
                           right=self.formula(f.right, bound, stack, taboo))
        if isinstance(f, (ir.Forall, ir.Exists)):
            for x in f.vars:
                if x in self.funcs or x in self.preds or x in self.progs:
                    # definition bodies mention the constant: binding its name
                    # here would capture them when they are expanded below
                    raise self.err(f, "a quantified variable that is not a constant of "
                                      "Definitions", f"'{x}'")
            q = "\\forall" if isinstance(f, ir.Forall) else "\\exists"
            inner = _bind(taboo, f.vars, f"the quantifier {q} {','.join(f.vars)}{_at(f)}")
            return replace(f, body=self.formula(f.body, bound | set(f.vars), stack, inner))
        if isinstance(f, (ir.Box, ir.Diamond)):
            program, after = self.program(f.program, bound, stack, taboo)
            return replace(f, program=program, body=self.formula(f.body, bound, stack, after))
        raise TypeError(f)

    def _no_primes(self, f, where: str):
        for n in nodes(f):
            if isinstance(n, ir.Differential):
                raise self.err(n, f"no differential symbols in {where}", "a primed term")

    # ---------------------------------------------------------- programs
    def _assignable(self, name: str, node, bound=frozenset()):
        # quantified names may be changed by programs under the quantifier
        if name in self.state or (name in bound and name not in self.funcs):
            return
        if name in self.funcs or name in self.preds:
            raise self.err(node, "a program variable", f"'{name}', a constant of Definitions")
        raise self.err(node, "a declared program variable", f"'{name}' (not declared)")

    def _writes(self, a: ir.Program, stack=()) -> set:
        """Variables ``a`` may write, HP definitions looked through (an
        uninterpreted program may write any: ``_ALL``)."""
        out = set()
        for n in nodes(a):
            if isinstance(n, (ir.Assign, ir.AssignAny)):
                out.add(n.var)
            elif isinstance(n, ir.ODE):
                out.update(x for x, _ in n.eqs)
            elif isinstance(n, ir.ProgramConst):
                d = self.progs.get(n.name)
                if d is None or d.body is None:
                    out.add(_ALL)
                elif n.name not in stack:
                    out |= self._writes(d.body, stack + (n.name,))
        return out

    def program(self, a: ir.Program, bound, stack=(), taboo=None):
        """The program with its definitions expanded, and the taboo after it
        (``taboo`` plus what it binds)."""
        taboo = _NONE if taboo is None else taboo
        if isinstance(a, ir.Assign):
            self._assignable(a.var, a, bound)
            term = self.term(a.term, bound, stack, taboo)
            return (replace(a, term=term),
                    _bind(taboo, (a.var,), f"the assignment {a.var} := ...{_at(a)}"))
        if isinstance(a, ir.AssignAny):
            self._assignable(a.var, a, bound)
            return a, _bind(taboo, (a.var,), f"the assignment {a.var} := *{_at(a)}")
        if isinstance(a, ir.Test):
            return replace(a, cond=self.formula(a.cond, bound, stack, taboo)), taboo
        if isinstance(a, ir.Seq):
            first, mid = self.program(a.first, bound, stack, taboo)
            second, after = self.program(a.second, bound, stack, mid)
            return replace(a, first=first, second=second), after
        if isinstance(a, ir.Choice):
            left, v = self.program(a.left, bound, stack, taboo)
            right, w = self.program(a.right, bound, stack, taboo)
            return replace(a, left=left, right=right), {**w, **v}
        if isinstance(a, ir.Loop):
            # from the second iteration on, the body runs after itself
            inner = _bind(taboo, sorted(self._writes(a.body, stack)),
                          f"the loop{_at(a)} (its body writes it)")
            body, _ = self.program(a.body, bound, stack, inner)
            # annotations are formulas of the state where they are used
            # (KeYmaera X expands them on their own): nothing bound there
            invs = tuple(self.formula(j, bound, stack, _NONE) for j in a.invariants)
            return replace(a, body=body, invariants=invs), inner
        if isinstance(a, ir.Dual):
            program, after = self.program(a.program, bound, stack, taboo)
            return replace(a, program=program), after
        if isinstance(a, ir.ODE):
            seen = set()
            for x, _ in a.eqs:
                self._assignable(x, a, bound)
                if x in seen:
                    raise self.err(a, "each variable once on the left of an ODE", f"'{x}' twice")
                seen.add(x)
            # the right-hand sides and the domain are read all along the flow
            inner = _bind(taboo, [x for x, _ in a.eqs], f"the ODE{_at(a)}")
            dom = None
            if a.domain is not None:
                # x' in a domain reads the right-hand side (KeYmaera X's
                # semantics; logic.modal): the box rules refuse it, the
                # composite checker's solution axiom gives it that meaning
                dom = self.formula(a.domain, bound, stack, inner)
            return (replace(a, eqs=tuple((x, self.term(e, bound, stack, inner)) for x, e in a.eqs),
                            domain=dom,
                            invariants=tuple(self.formula(c, bound, stack, _NONE)
                                             for c in a.invariants)),
                    inner)
        if isinstance(a, ir.ProgramConst):
            d = self.progs.get(a.name)
            if d is None:
                raise self.err(a, "a declared program", f"'{a.name}' (not declared as HP)")
            if d.body is None:
                # an uninterpreted program may write every variable
                return a, {**taboo, _ALL: f"the program '{a.name}'{_at(a)}"}
            if a.name in stack:
                raise self.err(a, "a non-recursive program", f"'{a.name}' used in itself")
            body, after = self.program(d.body, bound, stack + (a.name,), taboo)
            return _origin(body, a.name), after
        raise TypeError(a)


_ALL = "*"          # taboo key: every variable (after an uninterpreted program)
_NONE: Dict[str, str] = {}
_EVERY = {_ALL: "a differential"}


def _bind(taboo: Dict[str, str], names, binder: str) -> Dict[str, str]:
    out = dict(taboo)
    for x in names:
        out.setdefault(x, binder)
    return out


def _at(node) -> str:
    pos = getattr(node, "pos", None)
    return f" at {pos.line}:{pos.col}" if pos else ""


def _map_terms(node, fn):
    """``fn`` applied to every maximal term of a formula or program."""
    if isinstance(node, (ir.TrueF, ir.FalseF, ir.AssignAny, ir.ProgramConst)):
        return node
    if isinstance(node, ir.Cmp):
        return replace(node, left=fn(node.left), right=fn(node.right))
    if isinstance(node, ir.PredApp):
        return replace(node, args=tuple(fn(a) for a in node.args))
    if isinstance(node, ir.Not):
        return replace(node, arg=_map_terms(node.arg, fn))
    if isinstance(node, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
        return replace(node, left=_map_terms(node.left, fn), right=_map_terms(node.right, fn))
    if isinstance(node, (ir.Forall, ir.Exists)):
        return replace(node, body=_map_terms(node.body, fn))
    if isinstance(node, (ir.Box, ir.Diamond)):
        return replace(node, program=_map_terms(node.program, fn),
                       body=_map_terms(node.body, fn))
    if isinstance(node, ir.Assign):
        return replace(node, term=fn(node.term))
    if isinstance(node, ir.Test):
        return replace(node, cond=_map_terms(node.cond, fn))
    if isinstance(node, ir.Seq):
        return replace(node, first=_map_terms(node.first, fn), second=_map_terms(node.second, fn))
    if isinstance(node, ir.Choice):
        return replace(node, left=_map_terms(node.left, fn), right=_map_terms(node.right, fn))
    if isinstance(node, ir.Loop):
        return replace(node, body=_map_terms(node.body, fn),
                       invariants=tuple(_map_terms(j, fn) for j in node.invariants))
    if isinstance(node, ir.Dual):
        return replace(node, program=_map_terms(node.program, fn))
    if isinstance(node, ir.ODE):
        return replace(node, eqs=tuple((x, fn(e)) for x, e in node.eqs),
                       domain=None if node.domain is None else _map_terms(node.domain, fn),
                       invariants=tuple(_map_terms(c, fn) for c in node.invariants))
    raise TypeError(node)


def _hold_params(d):
    """``d``'s body with its parameters renamed to placeholders no .kyx
    name can equal (``#``), and the renaming. Arguments replace the
    placeholders only after the body's own definitions are expanded, so a
    parameter named like a program variable that a nested definition reads
    (``Real f(Real x) = x + g();`` with ``g() = x``) is never confused with it."""
    holders = {p.name: f"{p.name}#{d.name}" for p in d.params or ()}
    raw = substitute(d.body, {p: ir.Var(h) for p, h in holders.items()})
    return raw, holders


# KeYmaera X 4.x archives declare the interpreted functions they use
# (``R abs(R).``, ``R min(R,R).``: "special interpreted function symbol"):
# such a declaration, without a body and with the builtin's arity, is the
# builtin.
def _declares_builtin(d) -> bool:
    """``R abs(R).``, ``Real max(Real x, Real y);``: the library's function,
    declared (KeYmaera X 4.x checks such a declaration against
    InterpretedSymbols and means the interpreted symbol). A constant ``e`` or
    ``pi`` declared is the archive's own (see ``_FIXED_BUILTINS``)."""
    return (isinstance(d, ir.FuncDecl) and d.name in BUILTINS and BUILTINS[d.name] > 0
            and d.body is None and d.params is not None
            and len(d.params) == BUILTINS[d.name]
            and all(p.sort == "Real" for p in d.params))


def _origin(a: ir.Program, name: str) -> ir.Program:
    """Mark the choices written directly in HP ``name`` with its name."""
    if isinstance(a, ir.Choice):
        return replace(a, left=_origin(a.left, name), right=_origin(a.right, name),
                       origin=a.origin or name)
    if isinstance(a, ir.Seq):
        return replace(a, first=_origin(a.first, name), second=_origin(a.second, name))
    if isinstance(a, ir.Loop):
        return replace(a, body=_origin(a.body, name))
    return a


def elaborate(entry: ir.Entry, file: str = "<string>", source: str = "",
              shared: Tuple[ir.Decl, ...] = ()) -> Model:
    """Check an entry's declarations and expand its definitions."""
    lines = source.lstrip("\ufeff").split("\n") if source else []
    el = _Elaborator(file, lines, entry, shared)
    problem = el.formula(entry.problem)
    names = set(free_symbols(entry.problem)) | set(el.state) | set(el.funcs) | set(el.preds)
    names |= _all_identifiers(problem)
    return Model(file, entry, problem, frozenset(el.state), frozenset(el.constants),
                 dict(el.used_funcs), dict(el.used_preds), frozenset(names))


def _all_identifiers(node) -> set:
    """Every name in a formula: symbols, assigned and evolving variables,
    quantified variables (fresh names must avoid them all)."""
    out = set()
    for n in nodes(node):
        if isinstance(n, (ir.Var, ir.FuncApp, ir.PredApp, ir.ProgramConst)):
            out.add(n.name)
        elif isinstance(n, (ir.Assign, ir.AssignAny)):
            out.add(n.var)
        elif isinstance(n, ir.ODE):
            out.update(x for x, _ in n.eqs)
        elif isinstance(n, (ir.Forall, ir.Exists)):
            out.update(n.vars)
    return out
