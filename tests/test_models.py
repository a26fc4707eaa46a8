"""The paper's four drill models and model 5 (exact drift) are proved; the corpus's known-invalid
entries are never proved; its valid entries are never refuted."""

from __future__ import annotations

import pytest

from conftest import ENCODINGS
from drillsmt.checker import check_file
from drillsmt.verdict import Verdict

MODELS = sorted(ENCODINGS.glob("*.kyx"))
# model 5 has three entries: the model, a lemma, and the lemma's converse,
# which is false by design (the new guard is strictly more permissive)
EXPECTED = {"5-exact-drift.kyx": [Verdict.PROVED, Verdict.PROVED, Verdict.REFUTED]}


def test_there_are_the_models():
    # the paper's four, then theorems about them (5: exact drift, 6: a diamond)
    assert [m.name for m in MODELS] == ["1-basic-motion.kyx", "2-angular-motion.kyx",
                                        "3-friction.kyx", "4-time-triggered.kyx",
                                        "5-exact-drift.kyx", "6-reach-near-d.kyx"]


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_model_is_proved(path):
    rs = check_file(str(path))
    assert [r.verdict for r in rs] == EXPECTED.get(path.name, [Verdict.PROVED]), \
        [r.message for r in rs]
    for r in rs:
        if r.verdict == Verdict.PROVED:
            assert r.obligations and all(o.status == "valid" for o in r.obligations if o.used)


def _mutate(path, old, new, tmp_path):
    text = path.read_text()
    assert old in text, old
    out = tmp_path / path.name
    out.write_text(text.replace(old, new))
    return out


@pytest.mark.parametrize("model,old,new", [
    # time-triggered: the guard after T removed
    ("4-time-triggered.kyx", "?(wob = 0 & u = 0 | a2*Jr*wFinal/c <= d - posFinal);", "?(true);"),
    # time-triggered: the quadratic position bound also for a negative rate (paper, figure 5)
    ("4-time-triggered.kyx", "posFinal := pos + a1*wob*T + a2*w*T;",
     "posFinal := pos + a1*wob*T + a2*((u - friction)/Jr*T^2/2 + w*T);"),
    # time-triggered: no t <= T in the domain
    ("4-time-triggered.kyx", "& t <= T & t >= 0}", "& t >= 0}"),
    # angular: torque allowed without the stopping-distance condition
    ("2-angular-motion.kyx", "?(u > 0 & a2*Jr*w/c < d - pos);", "?(u > 0);"),
    # friction: weight on bit allowed without the stopping-distance condition
    ("3-friction.kyx", "?(wob > 0 & a2*Jr*w/c < d - pos);", "?(wob > 0);"),
    # basic: braking weaker than the maximum
    ("1-basic-motion.kyx", "++ acc := -B;", "++ acc := -B/2;"),
])
@pytest.mark.slow
def test_broken_variants_are_not_proved(model, old, new, tmp_path):
    [r] = check_file(str(_mutate(ENCODINGS / model, old, new, tmp_path)))
    assert r.verdict in (Verdict.UNPROVED, Verdict.REFUTED), r.message


def test_counterexample_file_is_never_proved(corpus_dir):
    rs = check_file(str(corpus_dir / "projects-benchmarks-counterexample.kyx"), timeout=2)
    assert len(rs) == 23
    assert not [r.entry for r in rs if r.verdict == Verdict.PROVED]
    # the plain ones are found as real counterexamples
    refuted = {r.entry for r in rs if r.verdict == Verdict.REFUTED}
    assert {"Unsound G, V", "Counterexample 3.18", "Counterexample 3.19"} <= refuted


def test_bouncing_ball_cex_is_never_proved(corpus_dir):
    [r] = check_file(str(corpus_dir / "release-bouncing-ball-cex.kyx"), timeout=2)
    assert r.verdict != Verdict.PROVED


VALID = ["projects-benchmarks-basic.kyx", "projects-benchmarks-essential.kyx",
         "projects-benchmarks-advanced.kyx", "projects-benchmarks-nonlinear.kyx",
         "projects-benchmarks-nonlinear2.kyx", "projects-lfcps-tutorial-CoastingCar.kyx",
         "projects-lics-lics4a-time-safe.kyx", "projects-popltutorial-time-safe.kyx",
         "projects-lics-bouncing-ball.kyx", "release-basictutorial.kyx"]


# SOURCES.md calls every entry of nonlinear2.kyx valid, but this one's
# Problem is `t=0 & \forall eps (...)` with no `->`: false in every state
# with t != 0 (it has no Tactic either). Its refutation must name such a state.
NOT_VALID_AS_WRITTEN = {"Benchmarks/Nonlinear/Laub-Loomis Stability"}


@pytest.mark.slow
def test_laub_loomis_as_written_is_refuted_at_t_not_zero(corpus_dir):
    rs = check_file(str(corpus_dir / "projects-benchmarks-nonlinear2.kyx"), timeout=1,
                    synthesis=False)
    [r] = [r for r in rs if r.entry in NOT_VALID_AS_WRITTEN]
    if r.verdict == Verdict.REFUTED:
        assert dict((n, v.rational) for n, v in r.counterexample.state)["t"] != 0
    else:
        assert r.verdict != Verdict.PROVED


@pytest.mark.slow
@pytest.mark.parametrize("name", VALID)
def test_valid_files_are_never_refuted(corpus_dir, name):
    # synthesis cannot refute (a failed proposal leaves the goals as written):
    # off here, for time; benchmarks/automation.py runs the corpus with it
    rs = check_file(str(corpus_dir / name), timeout=1, synthesis=False)
    assert rs and not [r.entry for r in rs if r.verdict == Verdict.REFUTED
                       and r.entry not in NOT_VALID_AS_WRITTEN]
    assert not [r.message for r in rs if "internal error" in r.message]


def test_second_corpus_is_never_refuted(corpus_more_dir):
    # SharedDefinitions and 4.x syntax, all valid (its SOURCES.md)
    for f in sorted(corpus_more_dir.glob("*.kyx")):
        rs = check_file(str(f), timeout=1, search=0, synthesis=False)
        assert rs and not [r.entry for r in rs if r.verdict in (Verdict.REFUTED, Verdict.ERROR)]


def test_small_case_studies_are_proved(corpus_dir):
    for name in ["projects-lfcps-tutorial-CoastingCar.kyx", "projects-lics-lics4a-time-safe.kyx",
                 "projects-popltutorial-time-safe.kyx", "projects-lics-bouncing-ball.kyx"]:
        [r] = check_file(str(corpus_dir / name))
        assert r.verdict == Verdict.PROVED, (name, r.message)
