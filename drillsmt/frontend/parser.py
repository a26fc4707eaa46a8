"""Recursive-descent parser: .kyx text -> immutable IR (``ir.Archive``).

Grammar and precedences follow ../shared/notes/kyx-syntax.md (KeYmaera X 5.x).
The parser only builds syntax; declaration rules (undeclared symbols,
arities, assignments to constants) are checked by ``elaborate``. Formulas
that start with ``(`` are ambiguous between a parenthesised term and a
parenthesised formula; the parser tries the comparison first and backtracks.
On failure it reports the furthest position reached, with what was expected
there.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Callable, Optional

from ..errors import KyxSyntaxError
from . import ir
from .lexer import Lexer, Token

ENTRY_KINDS = ("ArchiveEntry", "Theorem", "Lemma", "Exercise")
METADATA_KEYS = ("Description", "Title", "Link", "Author", "See", "Illustration", "Citation")
CMP_OPS = ("=", "!=", "<", "<=", ">", ">=")
RESERVED = {"true", "false", "End", "Problem", "Definitions", "ProgramVariables", "Tactic",
            "if", "else", "old"} | set(ENTRY_KINDS)


class _Fail(Exception):
    """Internal backtracking signal; the furthest one becomes the error."""


class Parser:
    def __init__(self, text: str, file: str = "<string>"):
        self.file = file
        self.lexer = Lexer(text, file)
        self.toks = self.lexer.tokens()
        self.i = 0
        self._far = (-1, set(), None)   # (token index, expected set, found token)
        # Packrat memo for terms and formulas by start token: without it the
        # term-or-formula backtracking at '(' is exponential in the nesting.
        self._memo: dict = {}
        self._bool_params: list = []    # (function, parameter) declared Bool: unsupported
        self._closers: list = []        # the brackets around the program being read

    # ---------------------------------------------------------- helpers
    @property
    def tok(self) -> Token:
        return self.toks[self.i]

    def peek(self, k: int = 1) -> Token:
        return self.toks[min(self.i + k, len(self.toks) - 1)]

    def pos(self, t: Optional[Token] = None) -> ir.Pos:
        t = t or self.tok
        return ir.Pos(self.file, t.line, t.col)

    def fail(self, expected: str):
        if self.i > self._far[0]:
            self._far = (self.i, {expected}, self.tok)
        elif self.i == self._far[0]:
            self._far[1].add(expected)
        raise _Fail()

    def note(self, expected: str):
        """Record that ``expected`` could stand here, without failing: a
        failure at this very token then lists it among the alternatives."""
        if self.i > self._far[0]:
            self._far = (self.i, {expected}, self.tok)
        elif self.i == self._far[0]:
            self._far[1].add(expected)

    def enclosed_program(self, closer: str) -> ir.Program:
        """A program inside brackets closed by ``closer`` (not consumed):
        where the program cannot go on, the closer is named as expected."""
        self._closers.append(repr(closer))
        try:
            return self.program()
        finally:
            self._closers.pop()

    def is_(self, text: str) -> bool:
        t = self.tok
        return t.text == text and t.kind in ("symbol", "ident")

    def accept(self, text: str) -> bool:
        if self.is_(text):
            self.i += 1
            return True
        return False

    def expect(self, text: str) -> Token:
        if not self.is_(text):
            self.fail(repr(text))
        t = self.tok
        self.i += 1
        return t

    def ident(self, what: str = "an identifier") -> Token:
        t = self.tok
        if t.kind != "ident" or t.text.startswith("\\") or t.text in RESERVED:
            self.fail(what)
        self.i += 1
        return t

    def string(self, what: str = "a quoted string") -> str:
        t = self.tok
        if t.kind != "string":
            self.fail(what)
        self.i += 1
        return bytes(t.text[1:-1], "utf-8").decode("unicode_escape") if "\\" in t.text \
            else t.text[1:-1]

    def attempt(self, fn: Callable):
        """Run ``fn``; on failure restore the position and return None."""
        save = self.i
        try:
            return fn()
        except _Fail:
            self.i = save
            return None

    def error(self) -> KyxSyntaxError:
        idx, expected, found = self._far
        if found is None:
            found, expected = self.tok, {"input"}
        exp = " or ".join(sorted(expected)) if len(expected) <= 4 else \
            ", ".join(sorted(expected)[:4]) + ", ..."
        return self.lexer.error(found.offset, exp, found.describe(), self._hint(idx))

    def _hint(self, idx: int) -> str:
        hint = self._arrow_hint(idx)
        if not hint and self._bool_params and "a term" in self._far[1] and 0 < idx < len(
                self.toks) and self.toks[idx - 1].text in ("(", ","):
            # a formula given as an argument of a function with a Bool parameter
            line = self.toks[idx].line
            before = {t.text for t in self.toks[:idx] if t.line == line}
            for f, b in self._bool_params:
                if f in before:
                    hint = (f"'{f}' has the Bool-typed parameter '{b}': drillsmt reads only "
                            f"Real parameters, so arguments must be terms")
                    break
        return hint

    def _arrow_hint(self, idx: int) -> str:
        """Explain a failure that follows ``x<-1``: KeYmaera X, and drillsmt
        with it, reads ``<-`` as the reverse implication, so that text means
        ``x <- 1`` and not ``x < -1``. Only a ``<-`` written directly before
        a number or a name, on the line of the failure, gets the hint."""
        toks = self.toks
        line = toks[idx].line if 0 <= idx < len(toks) else None
        for k in range(min(idx, len(toks) - 2), 0, -1):
            t = toks[k]
            if t.line != line:
                break
            nxt = toks[k + 1]
            if (t.kind == "symbol" and t.text == "<-" and nxt.offset == t.offset + 2
                    and nxt.kind in ("number", "ident")):
                return (f"'<-' at {t.line}:{t.col} is the reverse implication (as in "
                        f"KeYmaera X); for a comparison with a negative value write "
                        f"'< -{nxt.text}'")
        return ""

    def run(self, fn: Callable):
        try:
            return fn()
        except _Fail:
            raise self.error() from None

    # ---------------------------------------------------------- archive
    def archive(self) -> ir.Archive:
        def go():
            shared: tuple = ()
            if self.is_("Definitions"):
                shared = self.definitions_block()
            entries = []
            while self.tok.kind != "eof":
                entries.append(self.entry())
            if not entries:
                self.fail("'ArchiveEntry', 'Theorem', 'Lemma' or 'Exercise'")
            return ir.Archive(self.file, shared, tuple(entries))
        return self.run(go)

    def end_dot(self):
        self.expect("End")
        self.expect(".")

    def entry(self) -> ir.Entry:
        start = self.tok
        if not (start.kind == "ident" and start.text in ENTRY_KINDS):
            self.fail("'ArchiveEntry', 'Theorem', 'Lemma' or 'Exercise'")
        self.i += 1
        label = None
        if self.tok.kind == "ident" and self.peek().text == ":":
            label = self.tok.text
            self.i += 2
        name = self.string("a quoted entry name")
        metadata, defs, pvars, tactics = [], [], [], []
        problem = None
        # KeYmaera X writes metadata first, but archives in the wild also put
        # it after the Problem or the tactics; accept it anywhere in the entry.
        while not self.is_("End"):
            t = self.tok
            if t.kind == "ident" and t.text in METADATA_KEYS:
                self.i += 1
                metadata.append((t.text, self.string()))
                self.expect(".")
            elif self.is_("Definitions") and problem is None:
                defs.extend(self.definitions_block())
            elif self.is_("ProgramVariables") and problem is None:
                pvars.extend(self.program_variables_block())
            elif self.is_("Problem") and problem is None:
                self.i += 1
                problem = self.formula()
                self.end_dot()
            elif self.is_("Tactic") and problem is not None:
                self.i += 1
                tname = self.string("a quoted tactic name")
                raw = self.tok
                if raw.kind != "raw":
                    self.fail("tactic text")
                self.i += 1
                self.end_dot()
                tactics.append(ir.Tactic(tname, raw.text))
            elif problem is None:
                self.fail("'Definitions', 'ProgramVariables' or 'Problem'")
            else:
                self.fail("'Tactic' or 'End.'")
        if problem is None:
            self.fail("'Problem'")
        self.end_dot()
        return ir.Entry(start.text, name, label, tuple(metadata), tuple(defs), tuple(pvars),
                        problem, tuple(tactics), self.pos(start))

    def program_variables_block(self) -> list:
        self.expect("ProgramVariables")
        out = []
        while not self.is_("End"):
            sort = self.tok
            if sort.text != "Real":
                self.fail("'Real' or 'End.'")
            self.i += 1
            while True:
                t = self.ident("a variable name")
                out.append(ir.VarDecl(t.text, "Real", self.pos(t)))
                if not self.accept(","):
                    break
            self.expect(";")
        self.end_dot()
        return out

    def definitions_block(self) -> list:
        self.expect("Definitions")
        out = []
        while not self.is_("End"):
            out.extend(self.declaration())
        self.end_dot()
        return out

    def declaration(self) -> list:
        t = self.tok
        if t.text == "import":
            self.i += 1
            parts = []
            while not self.is_(";"):
                if self.tok.kind not in ("ident", "symbol") or self.tok.kind == "eof":
                    self.fail("an import path")
                parts.append(self.tok.text)
                self.i += 1
            self.expect(";")
            return [ir.Import("".join(parts), self.pos(t))]
        if t.text not in ("Real", "Bool", "HP"):
            self.fail("'Real', 'Bool', 'HP', 'import' or 'End.'")
        sort = t.text
        self.i += 1
        if sort == "HP":
            nt = self.ident("a program name")
            body = None
            if self.accept("::="):
                self.expect("{")
                body = self.enclosed_program("}") if not self.is_("}") else ir.Test(ir.TrueF())
                self.expect("}")
            self.expect(";")
            return [ir.ProgramDecl(nt.text, body, self.pos(nt))]
        decls = []
        while True:
            nt = self.ident("a symbol name")
            params = None
            if self.accept("("):
                ps = []
                while not self.is_(")"):
                    ps_sort = self.tok
                    if ps_sort.text not in ("Real", "Bool"):
                        self.fail("a parameter sort 'Real' or ')'")
                    self.i += 1
                    pn = self.ident("a parameter name")
                    ps.append(ir.Param(ps_sort.text, pn.text))
                    if ps_sort.text == "Bool":
                        self._bool_params.append((nt.text, pn.text))
                    if not self.accept(","):
                        break
                self.expect(")")
                params = tuple(ps)
            body = None
            if sort == "Real" and self.accept("="):
                body = self.term()
            elif sort == "Bool" and self.accept("<->"):
                body = self.formula()
            node = ir.FuncDecl if sort == "Real" else ir.PredDecl
            decls.append(node(nt.text, params, body, self.pos(nt)))
            if body is None and self.accept(","):
                continue
            break
        self.expect(";")
        return decls

    def _memoized(self, key: str, fn: Callable):
        k = (key, self.i)
        hit = self._memo.get(k)
        if hit is None:
            start = self.i
            try:
                node = fn()
                hit = (node, self.i)
            except _Fail:
                hit = (None, start)
            self._memo[k] = hit
        node, end = hit
        if node is None:
            raise _Fail()
        self.i = end
        return node

    # ---------------------------------------------------------- formulas
    def formula(self) -> ir.Formula:
        return self._memoized("formula", self._formula)

    def _formula(self) -> ir.Formula:
        left = self.imply()
        if self.is_("<->"):
            p = self.pos()
            self.i += 1
            return ir.Equiv(left, self.formula(), p)
        return left

    def imply(self) -> ir.Formula:
        left = self.disj()
        if self.is_("->"):
            p = self.pos()
            self.i += 1
            return ir.Imply(left, self.imply(), p)
        while self.is_("<-"):
            p = self.pos()
            self.i += 1
            left = ir.Imply(self.disj(), left, p)
        return left

    def disj(self) -> ir.Formula:
        left = self.conj()
        if self.is_("|"):
            p = self.pos()
            self.i += 1
            return ir.Or(left, self.disj(), p)
        return left

    def conj(self) -> ir.Formula:
        left = self.unary()
        if self.is_("&"):
            p = self.pos()
            self.i += 1
            return ir.And(left, self.conj(), p)
        return left

    def unary(self) -> ir.Formula:
        t, p = self.tok, self.pos()
        if self.accept("!"):
            return ir.Not(self.unary(), p)
        if t.kind == "ident" and t.text in ("\\forall", "\\exists"):
            self.i += 1
            names = [self.ident("a bound variable").text]
            while self.accept(","):
                names.append(self.ident("a bound variable").text)
            node = ir.Forall if t.text == "\\forall" else ir.Exists
            return node(tuple(names), self.unary(), p)
        if self.accept("["):
            prog = self.enclosed_program("]")
            self.expect("]")
            return ir.Box(prog, self.unary(), p)
        if self.accept("<"):
            prog = self.enclosed_program(">")
            self.expect(">")
            return ir.Diamond(prog, self.unary(), p)
        return self.atomic_formula()

    def atomic_formula(self) -> ir.Formula:
        t, p = self.tok, self.pos()
        if t.kind == "ident" and t.text in ("true", "false") and not self.peek().text in CMP_OPS:
            self.i += 1
            return ir.TrueF(p) if t.text == "true" else ir.FalseF(p)
        cmp = self.attempt(self.comparison)
        if cmp is not None:
            return cmp
        if self.accept("("):
            f = self.formula()
            self.expect(")")
            return f
        if t.kind == "ident" and t.text not in RESERVED and not t.text.startswith("\\"):
            self.i += 1
            args: tuple = ()
            if self.accept("("):
                args = self.arguments()
            return ir.PredApp(t.text, args, p)
        self.fail("a formula")

    def comparison(self) -> ir.Formula:
        left = self.term()
        t = self.tok
        if not (t.kind == "symbol" and t.text in CMP_OPS):
            self.fail("a comparison operator")
        p = self.pos()
        self.i += 1
        return ir.Cmp(t.text, left, self.term(), p)

    def arguments(self) -> tuple:
        """After '(': comma-separated terms up to ')'."""
        args = []
        if not self.accept(")"):
            args.append(self.term())
            while self.accept(","):
                args.append(self.term())
            self.expect(")")
        return tuple(args)

    # ------------------------------------------------------------- terms
    def term(self) -> ir.Term:
        return self._memoized("term", self._term)

    def _term(self) -> ir.Term:
        p = self.pos()
        if self.accept("-"):
            left = ir.Neg(self.product(), p)
        else:
            left = self.product()
        while self.tok.text in ("+", "-") and self.tok.kind == "symbol":
            op, p = self.tok.text, self.pos()
            self.i += 1
            left = ir.BinOp(op, left, self.product(), p)
        return left

    def product(self) -> ir.Term:
        left = self.factor()
        while self.tok.text in ("*", "/") and self.tok.kind == "symbol":
            op, p = self.tok.text, self.pos()
            self.i += 1
            left = ir.BinOp(op, left, self.factor(), p)
        return left

    def factor(self) -> ir.Term:
        p = self.pos()
        if self.accept("-"):
            return ir.Neg(self.factor(), p)
        base = self.atom()
        if self.is_("^") :
            p = self.pos()
            self.i += 1
            return ir.BinOp("^", base, self.factor(), p)
        return base

    def atom(self) -> ir.Term:
        t, p = self.tok, self.pos()
        if t.kind == "number":
            self.i += 1
            node = ir.Number(Fraction(t.text), p)
        elif t.kind == "ident" and t.text == "old" and self.peek().text == "(":
            self.i += 2
            arg = self.term()
            self.expect(")")
            node = ir.Old(arg, p)
        elif t.kind == "ident" and t.text not in RESERVED and not t.text.startswith("\\"):
            self.i += 1
            if self.accept("("):
                node = ir.FuncApp(t.text, self.arguments(), p)
            else:
                node = ir.Var(t.text, p)
        elif self.accept("("):
            node = self.term()
            self.expect(")")
        else:
            self.fail("a term")
        if self.is_("'"):
            self.i += 1
            node = ir.Differential(node, p)
        return node

    # ---------------------------------------------------------- programs
    def program(self) -> ir.Program:
        left = self.sequence()
        if self.is_("++"):
            p = self.pos()
            self.i += 1
            return ir.Choice(left, self.program(), p)
        return left

    def sequence(self) -> ir.Program:
        parts = [self.atomic_program()]
        while not (self.tok.kind == "eof" or self.tok.text in ("++", "}", "]", ">")
                   and self.tok.kind == "symbol"):
            if self._closers:
                self.note(self._closers[-1])
            parts.append(self.atomic_program())
        prog = parts[-1]
        for q in reversed(parts[:-1]):
            prog = ir.Seq(q, prog, q.pos)
        return prog

    def annotations(self) -> tuple:
        out = []
        while self.tok.kind == "annotation":
            if self.tok.text != "@invariant":
                self.fail("'@invariant'")
            self.i += 1
            self.expect("(")
            out.append(self.formula())
            while self.accept(","):
                out.append(self.formula())
            self.expect(")")
        return tuple(out)

    def atomic_program(self) -> ir.Program:
        t, p = self.tok, self.pos()
        if self.accept("?"):
            f = self.formula()
            self.expect(";")
            return ir.Test(f, p)
        if t.kind == "ident" and t.text == "if":
            self.i += 1
            self.expect("(")
            cond = self.formula()
            self.expect(")")
            self.expect("{")
            then = self.enclosed_program("}")
            self.expect("}")
            other: ir.Program = ir.Test(ir.TrueF(p), p)
            has_else = False
            if self.tok.kind == "ident" and self.tok.text == "else":
                self.i += 1
                self.expect("{")
                other = self.enclosed_program("}")
                self.expect("}")
                has_else = True
            self.accept(";")
            yes = ir.Seq(ir.Test(cond, p), then, p)
            no = ir.Seq(ir.Test(ir.Not(cond, p), p), other, p) if has_else else \
                ir.Test(ir.Not(cond, p), p)
            return ir.Choice(yes, no, p)
        if self.accept("{"):
            if self.tok.kind == "ident" and self.peek().text == "'" and self.peek(2).text == "=":
                prog = self.ode(p)
                if self.accept("*"):            # {x' = f}* : a loop of an ODE
                    prog = ir.Loop(prog, self.annotations(), p)
            else:
                body = self.enclosed_program("}")
                self.expect("}")
                if self.accept("*"):
                    prog = ir.Loop(body, self.annotations(), p)
                elif self.accept("^@"):
                    prog = ir.Dual(body, p)
                else:
                    prog = body
            self.accept(";")
            return prog
        if t.kind == "ident" and t.text not in RESERVED and not t.text.startswith("\\"):
            if self.peek().text == ":=":
                self.i += 2
                if self.accept("*"):
                    self.expect(";")
                    return ir.AssignAny(t.text, p)
                e = self.term()
                self.expect(";")
                return ir.Assign(t.text, e, p)
            if self.peek().text == ";":
                self.i += 2
                return ir.ProgramConst(t.text, p)
            if self.peek().text == "'" and self.peek(2).text == "=":
                # an ODE without braces is not .kyx syntax: say so
                self.fail("'{' before the ODE")
            self.i += 1
            self.fail("':=' or ';'")
        self.fail("a program")

    def ode(self, p: ir.Pos) -> ir.ODE:
        eqs = []
        while True:
            v = self.ident("an ODE variable")
            self.expect("'")
            self.expect("=")
            eqs.append((v.text, self.term()))
            if not self.accept(","):
                break
        domain = None
        if self.accept("&"):
            domain = self.formula()
        self.expect("}")
        return ir.ODE(tuple(eqs), domain, self.annotations(), p)


def parse_archive(text: str, file: str = "<string>") -> ir.Archive:
    return Parser(text, file).archive()


def parse_formula(text: str, file: str = "<string>") -> ir.Formula:
    ps = Parser(text, file)

    def go():
        f = ps.formula()
        if ps.tok.kind != "eof":
            ps.fail("end of formula")
        return f
    return ps.run(go)


def parse_program(text: str, file: str = "<string>") -> ir.Program:
    ps = Parser(text, file)

    def go():
        prog = ps.program()
        if ps.tok.kind != "eof":
            ps.fail("end of program")
        return prog
    return ps.run(go)


def parse_term(text: str, file: str = "<string>") -> ir.Term:
    ps = Parser(text, file)

    def go():
        t = ps.term()
        if ps.tok.kind != "eof":
            ps.fail("end of term")
        return t
    return ps.run(go)
