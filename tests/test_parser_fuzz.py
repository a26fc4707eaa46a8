"""Random edits of valid archives: the front end either reads them or says
why with its own error type, never anything else (no traceback for users).

Hypothesis runs derandomized (a fixed seed derived from the test), so a run
is repeatable; on a failure it prints the shrunk example."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import ENCODINGS
from drillsmt.checker import check_text
from drillsmt.errors import DrillsmtError
from drillsmt.frontend.elaborate import elaborate
from drillsmt.frontend.parser import parse_archive

SOURCES = [p.read_text() for p in sorted(ENCODINGS.glob("*.kyx"))]
TOKENS = ["{", "}", "(", ")", ";", "++", "*", "'", "=", "&", "->", "[", "]", "<", ">", "?",
          ":=", "End.", "Problem", "x", "0", "@invariant(", "\\forall", "/*", "\"", "\ufeff", "é"]


@st.composite
def edited(draw):
    text = draw(st.sampled_from(SOURCES))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["delete", "insert", "truncate"]))
        if op == "delete":
            j = min(len(text), i + draw(st.integers(1, 12)))
            text = text[:i] + text[j:]
        elif op == "insert":
            text = text[:i] + draw(st.sampled_from(TOKENS)) + text[i:]
        else:
            text = text[:i]
    return text


@settings(derandomize=True, max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(edited())
def test_front_end_reads_or_raises_its_own_error(text):
    try:
        archive = parse_archive(text, "fuzz.kyx")
        for e in archive.entries:
            elaborate(e, "fuzz.kyx", text, archive.shared_definitions)
    except DrillsmtError as e:
        msg = str(e)
        assert msg.startswith("fuzz.kyx:") or "unsupported" in msg.lower() or msg


@settings(derandomize=True, max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(edited())
def test_checker_never_crashes_on_edited_archives(text):
    for r in check_text(text, "fuzz.kyx", timeout=2):
        assert "internal error" not in r.message, r.message
