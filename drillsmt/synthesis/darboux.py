"""Darboux polynomials of an ODE (untrusted: each candidate becomes a cut
that the rules prove by dI or dbx, or drop).

A polynomial ``p`` of the evolving variables is a Darboux polynomial of
the field ``f`` when its Lie derivative is a polynomial multiple of it,
``p' = g*p``: then ``p = 0``, ``p > 0``, ``p >= 0``, ``p < 0``, ``p <= 0``
are each kept by the flow (KeYmaera X's dbx), whichever holds at the
start. Two sources, both exact (sympy over the rationals or the model's
constants):

- the irreducible factors of the polynomials the model names (the field's
  right-hand sides, the atoms of the precondition, postcondition, domain
  and written invariants): such a factor is Darboux when it divides its
  own Lie derivative (``x2' = x2*(2*x3 - 1)``);
- templates with a constant cofactor: for a linear field, ``p' = lam*p`` is
  an eigenvector of the Lie derivative on the polynomials of degree 1 or 2
  (sympy's exact eigenvectors; only rational eigenvalues, so that the
  candidate is a polynomial with rational coefficients).

The rules compute the cofactor themselves (by division), so a wrong
candidate here can only fail its obligations.
"""

from __future__ import annotations

from typing import Dict, List

import sympy

from ..frontend import ir
from ..frontend.walk import conjuncts

MAX_FACTORS = 12        # factor candidates per ODE
MAX_TEMPLATE = 15       # monomials of an eigenvector template
ZERO = 0


def _lie(p, field_: Dict[sympy.Symbol, object]):
    return sympy.expand(sum(sympy.diff(p, x) * fx for x, fx in field_.items()))


def _divides(p, q, gens) -> bool:
    try:
        _, r = sympy.div(sympy.Poly(q, *gens), sympy.Poly(p, *gens))
    except Exception:       # not polynomial in the evolving variables
        return False
    return r.is_zero


def polynomials_of(formulas, to_sympy) -> list:
    """``left - right`` of every comparison among the conjuncts (and
    disjuncts, negations opened) of ``formulas``, as sympy expressions."""
    out = []

    def walk(f):
        if isinstance(f, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
            walk(f.left)
            walk(f.right)
        elif isinstance(f, ir.Not):
            walk(f.arg)
        elif isinstance(f, ir.Cmp):
            try:
                out.append(sympy.expand(to_sympy(f.left) - to_sympy(f.right)))
            except Exception:
                pass
    for f in formulas:
        for c in conjuncts(f):
            walk(c)
    return out


def darboux(field_: Dict[str, object], clock: str, polys) -> List[object]:
    """Darboux polynomials (sympy expressions) of ``field_`` (evolving name
    -> right-hand side, sympy), the clock aside: factors of ``polys`` and of
    the right-hand sides, then eigenvectors of a linear field."""
    names = sorted(x for x in field_ if x != clock)
    gens = [sympy.Symbol(x, real=True) for x in names]
    if not gens:
        return []
    fs = {g: sympy.expand(field_[x]) for g, x in zip(gens, names)}
    if any(not v.is_polynomial(*gens) for v in fs.values()):
        return []
    out, seen = [], set()

    def add(p):
        p = sympy.expand(p)
        if p.is_number or not (p.free_symbols & set(gens)):
            return
        try:
            _, fl = sympy.factor_list(p, *gens)
        except Exception:
            fl = [(p, 1)]
        if sum(e for _, e in fl) > 1:
            return          # a product: its factors' sign cuts say as much
        # one representative up to a constant factor (leading coefficient 1)
        try:
            lc = sympy.Poly(p, *gens).LC()
        except Exception:
            return
        p = sympy.expand(p / lc)
        if p in seen:
            return
        seen.add(p)
        out.append(p)

    cands = []
    for q in list(polys) + list(fs.values()):
        try:
            _, fl = sympy.factor_list(q, *gens)
        except Exception:
            continue
        for f, _ in fl:
            if f.free_symbols & set(gens) and f not in cands:
                cands.append(f)
    for f in cands[:4 * MAX_FACTORS]:
        if len(out) >= MAX_FACTORS:
            break
        if _divides(f, _lie(f, fs), gens):
            add(f)
    for p in _eigen(fs, gens):
        add(p)
    if len(out) < MAX_FACTORS:
        for p in _diagonal_cofactors(fs, gens):
            add(p)
    return out


MAX_COFACTORS = 8       # constant cofactors tried by ``_diagonal_cofactors``


def _diagonal_cofactors(fs, gens) -> list:
    """Polynomials p of degree 1 or 2 with p' = lam*p for a constant lam
    among the field's diagonal coefficients d_i (of x_i in x_i') and their
    sums d_i + d_j (the exponents a monomial's cofactor collects): for a
    fixed lam, p' - lam*p = 0 is linear in p's coefficients (its nullspace,
    exact, over the constants). For nonlinear fields and symbolic
    coefficients, where ``_eigen`` does not apply (the Lorenz system's
    x^2 - 2*s*z with b = 2*s: lam = -b)."""
    from .odecuts import nullspace
    if len(gens) > 4:
        return []
    try:
        diag = [sympy.Poly(fs[g], *gens).coeff_monomial(g) for g in gens]
    except Exception:
        return []
    lams = []
    for i, a in enumerate(diag):
        for b in [sympy.Integer(0)] + diag[i:]:
            lam = sympy.expand(a + b)
            if lam != 0 and lam not in lams:
                lams.append(lam)
    monos = [m for m in sorted(sympy.itermonomials(gens, 2), key=sympy.default_sort_key)
             if m != 1]
    if len(monos) > MAX_TEMPLATE:
        return []
    cs = sympy.symbols(f"c#0:{len(monos)}")
    p = sum(c * m for c, m in zip(cs, monos))
    lie = sympy.expand(_lie(p, fs))
    out = []
    for lam in lams[:MAX_COFACTORS]:
        e = sympy.expand(lie - lam * p)
        try:
            eqs = sympy.Poly(e, *gens).coeffs()
        except Exception:
            continue
        rows = sympy.Matrix([[sympy.diff(q, c) for c in cs] for q in eqs])
        for v in nullspace(rows)[:2]:
            q = sympy.cancel(sympy.together(sum(c * m for c, m in zip(v, monos))))
            if q == 0:
                continue
            # the polynomial part, without the constants' common factor (a
            # cut must not divide by a constant of unknown sign)
            num = sympy.fraction(q)[0]
            try:
                q = sympy.Poly(num, *gens).primitive()[1].as_expr()
            except Exception:
                continue
            out.append(sympy.expand(q))
    return out


def _eigen(fs, gens) -> list:
    """Polynomials p of degree 1 (and 2 in two or three variables) with
    p' = lam*p for a rational lam, for a linear field (constant
    coefficients)."""
    try:
        if any(sympy.Poly(v, *gens).total_degree() > 1 for v in fs.values()):
            return []
    except Exception:
        return []
    if any(v.free_symbols - set(gens) for v in fs.values()):
        return []       # symbolic coefficients: eigenvalues are not rational in general
    out = []
    for deg in (1, 2):
        monos = sorted((m for m in sympy.itermonomials(gens, deg)
                        if sympy.Poly(m, *gens).total_degree() == deg),
                       key=sympy.default_sort_key)
        if len(monos) > MAX_TEMPLATE:
            break
        # the Lie derivative maps homogeneous polynomials of degree deg to
        # themselves (the constant parts of an affine field aside: then skip)
        if any(sympy.Poly(v, *gens).coeff_monomial(1) != 0 for v in fs.values()):
            return out
        cols = []
        for m in monos:
            lm = sympy.Poly(_lie(m, fs), *gens)
            cols.append([lm.coeff_monomial(n) for n in monos])
        mat = sympy.Matrix(cols).T
        try:
            vecs = mat.eigenvects()
        except Exception:
            continue
        for lam, _, vs in vecs:
            if not lam.is_rational:
                continue
            for v in vs:
                p = sum(c * m for c, m in zip(v, monos))
                if p != 0:
                    out.append(sympy.expand(p))
    return out
