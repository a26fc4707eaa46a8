"""The sequent decomposition is an equivalence (logic/sequent.py): for
random propositional formulas over modal atoms, the conjunction of the
sequents has the formula's truth value under every valuation of the atoms.
A wrong rule (a non-invertible split, a lost or duplicated atom, a side
swapped) gives a valuation where they differ: then a proof of the sequents
proves a false formula, or a false sequent refutes a true one.

Hypothesis runs derandomized (a fixed seed derived from the test), so a
run gives the same examples every time."""

from __future__ import annotations

import itertools
from fractions import Fraction

from hypothesis import given, settings, strategies as st

from drillsmt.frontend import ir
from drillsmt.logic.sequent import sequents

# modal atoms: boxes of loops (the decomposition never looks inside them)
ATOMS = [ir.Box(ir.Loop(ir.Assign("x", ir.Var("x"))),
                ir.Cmp(">=", ir.Var("x"), ir.Number(Fraction(k)))) for k in range(3)]


def formulas():
    leaf = st.sampled_from(ATOMS)
    return st.recursive(leaf, lambda sub: st.one_of(
        st.builds(ir.And, sub, sub), st.builds(ir.Or, sub, sub),
        st.builds(ir.Imply, sub, sub), st.builds(ir.Equiv, sub, sub),
        st.builds(ir.Not, sub), st.just(ir.TrueF()), st.just(ir.FalseF())), max_leaves=8)


def value(f, val) -> bool:
    if isinstance(f, ir.Box):
        return val[ATOMS.index(f)]
    if isinstance(f, ir.TrueF):
        return True
    if isinstance(f, ir.FalseF):
        return False
    if isinstance(f, ir.Not):
        return not value(f.arg, val)
    a, b = value(f.left, val), value(f.right, val)
    return {ir.And: a and b, ir.Or: a or b, ir.Imply: (not a) or b,
            ir.Equiv: a == b}[type(f)]


@settings(derandomize=True, max_examples=300, deadline=None, database=None)
@given(formulas())
def test_sequents_are_equivalent_to_the_formula(f):
    seqs = sequents(f)
    for val in itertools.product((False, True), repeat=len(ATOMS)):
        holds = all(any(not value(a, val) for a in s.antecedent)
                    or any(value(c, val) for c in s.succedent) for s in seqs)
        assert holds == value(f, val)


def test_a_known_split():
    p, q = ATOMS[0], ATOMS[1]
    # |- p <-> q: (p |- q) and (q |- p)
    seqs = sequents(ir.Equiv(p, q))
    assert {(s.antecedent, s.succedent) for s in seqs} == {((p,), (q,)), ((q,), (p,))}
