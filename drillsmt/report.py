"""Text, JSON and Markdown renderings of results, and the report's plots.
Reads results; never changes them.

``write_reports`` (``check --report DIR``) writes one Markdown page per entry
that is not proved, with PNG plots of the replayed run next to it, and an
index of all entries. matplotlib is imported only there, so that plain
``check`` stays fast. Every file is written to a temporary name and renamed
into place, so a reader never sees half a file.
"""

from __future__ import annotations

import io
import json
import os
import re
import tempfile
import textwrap
from typing import Dict, List, Optional, Sequence, Tuple

from . import explain
from .frontend import printer
from .verdict import EntryResult, Verdict


def entry_json(r: EntryResult) -> dict:
    cex = None
    if r.counterexample is not None:
        c = r.counterexample
        cex = {
            "obligation": c.obligation,
            "branch": c.branch,
            "genuine": c.genuine,
            "explanation": c.explanation,
            "state": {k: v.exact for k, v in c.state},
            "initial": list(c.initial),
            "durations": list(c.durations),
            "decimal": {k: v.decimal for k, v in c.state},
            "classification": c.classification or explain.NONE,
            "replay_explanation": explain.replay_explanation(c),
            "violated": c.violated or None,
            "trace": explain.trace_points(c.run),
            "final": {k: v for k, v in getattr(c, "final", ())} or None,
        }
    return {
        "file": r.file,
        "entry": r.entry,
        "verdict": str(r.verdict),
        "seconds": round(r.seconds, 6),
        "message": r.message,
        "notes": list(r.notes),
        "timeout": r.timeout,
        "seed": r.seed,
        "obligations": [
            {
                "id": o.obligation.id,
                "rule": o.obligation.rule,
                "branch": o.obligation.branch,
                "status": o.status,
                "taken": o.used,          # False: an alternative tried and not used
                "seconds": round(o.seconds, 6),
                **({"reason": o.reason} if o.reason else {}),
                **({"solver": o.solver} if o.solver else {}),
                # the synthesised annotation the obligation was proved under
                **({"synthesised": o.obligation.note}
                   if o.obligation.note.startswith("synthesised") else {}),
            }
            for o in r.obligations
        ],
        "counterexample": cex,
        "sanity": sanity_json(r.sanity),
    }


def sanity_json(sa) -> Optional[dict]:
    """The sanity diagnostics of a proved entry (None: not computed)."""
    if sa is None:
        return None
    return {
        "vacuous": sa.vacuous,
        "flags": [f"{i.check} {i.what} on {i.where}: {i.explanation}"
                  for i in sa.items if i.status == "vacuous"],
        "items": [{"check": i.check, "where": i.where, "what": i.what, "status": i.status,
                   "explanation": i.explanation} for i in sa.items],
        "tests": sa.tests,
        "tests_passable": sa.tests_ok,
        "tests_unreached": sa.tests_unreached,
        "queries": sa.queries,
        "seconds": round(sa.seconds, 6),
    }


def sanity_summary(sa) -> str:
    """One line: what was checked and how it came out."""
    counts: Dict[str, Dict[str, int]] = {}
    for i in sa.items:
        counts.setdefault(i.check, {}).setdefault(i.status, 0)
        counts[i.check][i.status] += 1

    def part(check, noun):
        c = counts.get(check, {})
        n = sum(c.values())
        return f"{c.get('ok', 0)}/{n} {noun}" if n else None
    bits = [part("assumptions", "assumptions satisfiable"),
            part("invariant", "invariants satisfiable"),
            f"{sa.tests_ok}/{sa.tests} tests passable" +
            (f" ({sa.tests_unreached} unreached)" if sa.tests_unreached else ""),
            part("ode", "ODEs run for positive time")]
    head = "VACUOUS" if sa.vacuous else "ok" if all(i.status == "ok" for i in sa.items) \
        and sa.tests_ok == sa.tests else "not all shown"
    return f"{head}: " + ", ".join(b for b in bits if b) + \
        f" ({sa.queries} queries, {sa.seconds:.3f} s)"


def results_json(results: List[EntryResult]) -> str:
    return json.dumps({"results": [entry_json(r) for r in results]}, indent=2)


def _compact(branch: str) -> str:
    """Table form of a branch path: 'ctrl choice 2 (u := 0)' -> 'ctrl#2 (u := 0)'."""
    b = branch[len("loop / "):] if branch.startswith("loop / ") else branch
    return b.replace(" choice ", "#").replace("choice ", "#")


def _trim(s: str, w: int) -> str:
    """Shorten from the middle: a branch's start and its end both matter."""
    if len(s) <= w:
        return s
    head = w // 3
    return s[:head] + "…" + s[len(s) - (w - head - 1):]


def entry_text(r: EntryResult, verbose: bool = False) -> str:
    head = f"{r.entry or r.file}  [{r.file}]" if r.entry else r.file
    vacuous = "  [VACUOUS: see sanity]" if r.sanity is not None and r.sanity.vacuous else ""
    lines = [f"== {head}", f"   verdict: {str(r.verdict).upper()}  ({r.seconds:.3f} s)  "
             f"{r.message}{vacuous}"
             if r.verdict != Verdict.ERROR else f"   verdict: ERROR\n{_indent(r.message)}"]
    if r.obligations:
        rows = [("id", "rule", "branch", "status", "seconds")]
        for o in r.obligations:
            st = o.status if o.used else f"({o.status}, not taken)"
            rows.append((o.obligation.id, o.obligation.rule,
                         o.obligation.branch if verbose else _trim(_compact(o.obligation.branch), 100),
                         st,
                         f"{o.seconds:.4f}"))
        widths = [max(len(row[i]) for row in rows) for i in range(5)]
        for row in rows:
            lines.append("   " + "  ".join(c.ljust(widths[i]) if i < 4 else c.rjust(widths[i])
                                          for i, c in enumerate(row)))
        total = sum(o.seconds for o in r.obligations)
        lines.append(f"   {len(r.obligations)} obligations, solver time {total:.3f} s")
        if r.verdict == Verdict.PROVED:
            lines.append(f"   proved: {_proof_record(r)}")
    for n in r.notes:
        lines.append(f"   note: {n}")
    if r.sanity is not None:
        lines.append(f"   sanity: {sanity_summary(r.sanity)}")
        for i in r.sanity.items:
            if i.status != "ok":
                where = i.where if verbose else _trim(_compact(i.where), 100)
                lines.append(f"     {i.status.upper()}: {i.check} {i.what} on {where}: "
                             f"{i.explanation}")
    if r.counterexample is not None:
        c = r.counterexample
        kind = "real counterexample" if c.genuine else "counterexample to the obligation " \
                                                      "(not a confirmed run)"
        lines.append(f"   {kind} for {c.obligation} on {c.branch}: {c.explanation}")
        if c.genuine and _model_is_run_start(c):
            titles = ("initial state", "along the run")
        else:
            # the obligation's symbols: as written in the model, and versions
            # the proof introduced (x_1: a later value of x, e.g. at the start
            # of a loop step; t_1: the duration of a solved ODE)
            titles = ("symbols of the model", "versions introduced by the proof")
        groups = [(titles[0], [kv for kv in c.state if kv[0] in c.initial]),
                  (titles[1], [kv for kv in c.state if kv[0] not in c.initial])]
        for title, kvs in groups:
            if kvs:
                lines.append(f"     {title}:")
            for k, v in kvs:
                dec = f"  (= {v.decimal})" if v.decimal != v.exact else ""
                role = "  (duration of an ODE)" if k in c.durations else ""
                lines.append(f"       {k} = {v.exact}{dec}{role}")
        lines += _replay_lines(r)
    return "\n".join(lines)


def entry_line(r: EntryResult, report: Optional[str] = None) -> str:
    """One line per entry, the default output of ``check``: verdict,
    seconds, obligations, file and entry; for an entry not proved the first
    failing (or undecided) obligation and where to see more (``report``: the
    entry's report page; else the counterexample is shown by ``-v``). An
    error's message follows on indented lines (it may carry a caret)."""
    n = sum(1 for o in r.obligations if o.used)      # taken (alternatives tried: -v)
    what = f"{r.file}: {r.entry}" if r.entry else r.file
    noun = "obligations" if n != 1 else "obligation "
    head = f"{str(r.verdict).upper():<11} {r.seconds:7.2f} s {n:5d} {noun}  {what}"
    if r.verdict == Verdict.PROVED:
        vac = "  [VACUOUS: see sanity with -v]" if r.sanity is not None and r.sanity.vacuous else ""
        return head + vac
    if r.verdict == Verdict.ERROR:
        return head + "\n" + _indent(r.message)
    first = explain.failing(r)
    c = r.counterexample
    if r.verdict == Verdict.UNKNOWN:      # what was not decided, not what failed before it
        first = next((o for o in r.obligations if o.used and o.status == "unknown"), None)
        if r.message.startswith("unknown: budget"):
            first = None
    broken = f"a real run violates `{_trim(c.violated, 60)}`" \
        if c is not None and c.genuine and c.violated else ""
    if first is not None and (c is None or c.obligation == first.obligation.id):
        ob = first.obligation
        why = broken or _trim(first.reason or str(first.status), 70)
        bits = [f"{ob.id} {ob.rule} on {_trim(_compact(ob.branch), 60)}: {why}"]
    elif broken:       # BMC's run: no obligation of its own
        bits = [f"{broken} ({c.branch})"]
    else:
        bits = [_trim(r.message, 120)]
    if report is not None:
        bits.append(f"report: {report}")
    elif c is not None:
        bits.append(("counterexample" if c.genuine else "solver's model") + ": -v")
    return head + " -- " + "; ".join(bits)


def _model_is_run_start(c) -> bool:
    """Do the model's symbols as written hold the replayed run's start? (A
    refutation found by replaying a loop step starts from the step's
    versions, x_1, not from the symbols as written.)"""
    if c.run is None:
        return True
    start = dict(explain.start_state(c.run))
    for k, v in c.state:
        if k in c.initial and k in start and v.rational is not None:
            if abs(float(start[k]) - float(v.rational)) > 1e-12 * (1 + abs(float(v.rational))):
                return False
    return True


def _replay_lines(r: EntryResult) -> List[str]:
    """The short version of the report: class, what it means, the violated
    conjunct, and where the replayed run starts."""
    c = r.counterexample
    cls = explain.classification(r)
    out = [f"   replay: {cls}: {explain.SUMMARY[cls]}"]
    if r.verdict == Verdict.REFUTED and cls != explain.GENUINE:
        out.append("     (the verdict rests on the exact re-check; the sampled replay "
                   "missed the violation)")
    why = explain.replay_explanation(c)
    if why and why != c.explanation:
        out.append(f"     {why}")
    ob = explain.failing(r)
    ob = ob.obligation if ob is not None else None
    if c.run is not None:
        v = explain.first_violation(c.run, explain.slacks(ob)) if ob is not None else None
        what = c.violated or (v.text if v else "")
        if what:
            when = f" (first recorded at t = {v.time:.4g})" if v and v.text == what else ""
            out.append(f"     violated along the run: `{what}`{when}")
        names = explain.salient(r, ob) if ob is not None else []
        shown = explain.start_summary(c.run, names) or list(explain.start_state(c.run))[:8]
        out.append("     run starts at: " + ", ".join(f"{k} = {explain.show(x)}"
                                                     for k, x in shown))
        chosen = [d for d in explain.decisions(c.run) if ":= *" in d or d.startswith("ODE")]
        if chosen:
            out.append("     then: " + "; ".join(chosen))
    return out


def _indent(s: str) -> str:
    return "\n".join("   " + line for line in s.splitlines())


def summary_text(results: List[EntryResult], seconds: float) -> str:
    counts = {}
    for r in results:
        counts[str(r.verdict)] = counts.get(str(r.verdict), 0) + 1
    parts = ", ".join(f"{n} {v}" for v, n in sorted(counts.items()))
    vac = sum(1 for r in results if r.sanity is not None and r.sanity.vacuous)
    if vac:
        parts += f" ({vac} of them vacuous: see sanity)"
    solver = sum(o.seconds for r in results for o in r.obligations)
    nobs = sum(len(r.obligations) for r in results)
    noun = "entry" if len(results) == 1 else "entries"
    return (f"total: {len(results)} {noun}: {parts}; {nobs} obligations, "
            f"solver {solver:.3f} s, wall {seconds:.3f} s")


# ================================================================ reports
class ReportError(Exception):
    """The report folder cannot be written (the CLI exits 2)."""


def atomic_write(path: str, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder
    and a rename: ``path`` is either the old file or the whole new one."""
    folder = os.path.dirname(path) or "."
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.basename(path)[-16:], dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def prepare_dir(directory: str) -> None:
    """Create the report folder and make sure files can be written there,
    before any checking starts. Raises ReportError with a plain message."""
    if os.path.exists(directory) and not os.path.isdir(directory):
        raise ReportError(f"cannot write the report to {directory}: it is a file, "
                          f"not a folder")
    try:
        os.makedirs(directory, exist_ok=True)
        atomic_write(os.path.join(directory, ".drillsmt-write-test"), b"")
        os.unlink(os.path.join(directory, ".drillsmt-write-test"))
    except OSError as e:
        raise ReportError(f"cannot write the report to {directory}: "
                          f"{e.strerror or e}") from None


def _slug(s: str, limit: int = 48) -> str:
    s = re.sub(r"[^a-z0-9]+", "-", s.lower()).strip("-")
    if len(s) > limit:
        cut = s[:limit + 1]
        s = cut[:cut.rfind("-")] if "-" in cut[limit // 2:] else s[:limit]
    return s.strip("-") or "entry"


def report_names(results: Sequence[EntryResult]) -> List[str]:
    """``<file-stem>--<entry-slug>`` per result, unique within the run."""
    out, taken = [], {}
    for r in results:
        stem = re.sub(r"[^A-Za-z0-9._-]+", "-", os.path.splitext(os.path.basename(r.file))[0])
        base = f"{stem or 'file'}--{_slug(r.entry or 'file')}"
        n = taken.get(base, 0) + 1
        taken[base] = n
        out.append(base if n == 1 else f"{base}-{n}")
    return out


def write_reports(results: Sequence[EntryResult], directory: str) -> List[str]:
    """Write a report (Markdown and PNG plots) per entry that is not proved,
    and ``index.md``. Returns the paths written; ReportError if the folder
    cannot be written."""
    prepare_dir(directory)
    written = []
    names = report_names(results)
    try:
        for r, base in zip(results, names):
            if r.verdict != Verdict.PROVED:
                written += write_entry_report(r, directory, base)
            elif r.witnesses:          # a diamond proved by a run: show the run
                written += write_witness_report(r, directory, base)
        index = os.path.join(directory, "index.md")
        atomic_write(index, index_markdown(results, names).encode("utf-8"))
        written.append(index)
    except OSError as e:
        raise ReportError(f"cannot write the report to {directory}: "
                          f"{e.strerror or e}") from None
    return written


def write_entry_report(r: EntryResult, directory: str, base: str) -> List[str]:
    written = []
    plots: List[Tuple[str, str, str]] = []    # (title, file name, caption)
    plot_error = ""
    c = r.counterexample
    if c is not None and c.run is not None and c.run.points:
        try:
            for key, title, caption, png in _plots(r):
                name = f"{base}--{key}.png"
                atomic_write(os.path.join(directory, name), png)
                written.append(os.path.join(directory, name))
                plots.append((title, name, caption))
        except OSError:
            raise
        except Exception as e:     # a plotting bug loses the plots, not the report
            plot_error = f"{type(e).__name__}: {e}"
    md = entry_markdown(r, plots, plot_error)
    path = os.path.join(directory, base + ".md")
    atomic_write(path, md.encode("utf-8"))
    return [path] + written


def write_witness_report(r: EntryResult, directory: str, base: str) -> List[str]:
    """The page of an entry proved by witness runs (diamonds): each run as
    confirmed (start, decisions, flows, final state) and its plot."""
    written: List[str] = []
    L = [f"# {r.entry or r.file}", "", f"File: `{r.file}`", "",
         f"**Verdict: proved.** {r.message}", "",
         "A diamond `<a>P` is proved by one run of `a` that ends in `P`, confirmed by the "
         "rigorous executor in exact or interval arithmetic; the plot below is the same run "
         "through the float simulator (advice, not evidence).", ""]
    for i, w in enumerate(r.witnesses, 1):
        L += [f"## Witness {i}: {_code(w.diamond)}", "", w.text, ""]
        if w.trace is None or not getattr(w.trace, "points", None) or w.model is None:
            L += ["(The simulator could not follow this run: no plot.)", ""]
            continue
        name = f"{base}--witness{i}.png"
        try:
            from .commands.simulate import plot
            plot(w.model, w.trace, os.path.join(directory, name))
        except OSError:
            raise
        except Exception as e:      # a plotting bug loses the plot, not the page
            L += [f"(No plot: {type(e).__name__}: {e}.)", ""]
            continue
        written.append(os.path.join(directory, name))
        L += [f"![witness {i}]({name})", "",
              f"{len(w.trace.points)} recorded states over "
              f"{w.trace.points[-1].time:.6g} time units; the goal's slack is the "
              "postcondition panel (at or above zero where the goal holds).", ""]
    path = os.path.join(directory, base + ".md")
    atomic_write(path, "\n".join(L).encode("utf-8"))
    return [path] + written


# ----------------------------------------------------------- Markdown
def _md_cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def _code(s: str) -> str:
    """Inline code that survives backticks inside."""
    return f"`` {s} ``" if "`" in s else f"`{s}`"


def _roles(ob, names: Sequence[str], initial: Sequence[str] = (),
           durations: Sequence[str] = (), run_start: bool = False) -> Dict[str, str]:
    """What each name of a model stands for, from how the obligation's
    branch is replayed (``Obligation.replay``)."""
    rec = getattr(ob, "replay", None)
    roles: Dict[str, str] = {}
    if rec is not None:
        for x, sym in rec.start:
            roles.setdefault(sym, f"`{x}` at the start of the replayed branch")
        for d in rec.decisions:
            if d[0] == "any":
                roles.setdefault(d[2], f"chosen by `{d[1]} := *`")
            elif d[0] == "ode":
                if d[1]:
                    roles.setdefault(d[1], "duration of an ODE")
                for x, sym in d[2]:
                    roles.setdefault(sym, f"`{x}` at the end of the ODE")
    for k in durations:
        roles[k] = "duration of an ODE"
    starts = dict(rec.start) if rec is not None else {}
    for k in names:
        if run_start and k in initial:
            roles[k] = "initial state of the run"
        elif k in roles:
            continue
        elif k in starts and starts[k] != k:
            roles[k] = f"`{k}` in the Problem's assumptions (this branch starts from " \
                       f"`{starts[k]}`)"
        elif rec is not None and k not in starts and k in initial:
            roles[k] = "constant (as written in the model)"
        elif k in initial or not re.search(r"_\d+$", k):
            roles[k] = "as written in the model"
        else:
            roles[k] = "a version the proof introduced"
    return roles


_FOUND_BY = {"bmc": "bounded model checking of the unrolled program"}


def _solver_model(r: EntryResult, res):
    """The solver's model of the failing obligation (the counterexample's
    state is the run's start when a replay refuted the entry)."""
    if res is not None and res.model:
        return res.model
    return r.counterexample.state if r.counterexample is not None else ()


def entry_markdown(r: EntryResult, plots=(), plot_error: str = "") -> str:
    c = r.counterexample
    res = explain.failing(r)
    ob = res.obligation if res is not None else None
    cls = explain.classification(r)
    L = [f"# {r.entry or os.path.basename(r.file)}", ""]
    L += [f"- **File:** `{r.file}`", f"- **Entry:** {r.entry or '(none)'}",
          f"- **Verdict:** `{r.verdict}`"]
    if cls:
        L.append(f"- **Classification:** {cls}")
    L += ["", "**Message:**", "", "```", textwrap.fill(r.message, 100,
                                                       break_long_words=False,
                                                       break_on_hyphens=False), "```", ""]
    for n in r.notes:
        L.append(f"> note: {n}")
    if r.notes:
        L.append("")

    if cls:
        L += [f"## Classification: {cls}", ""]
        if r.verdict == Verdict.REFUTED and cls != explain.GENUINE:
            L += [f"> The verdict `refuted` rests on the exact re-check of the obligation's "
                  f"model (see the message). The replay below samples the run and did not see "
                  f"the violation (for example one that lasts a single instant between two "
                  f"samples), so its class, {cls}, does not describe this entry.", ""]
        why = explain.replay_explanation(c)
        L += [why[:1].upper() + why[1:] + ("" if why.endswith(".") else "."), ""]
        L += [f"**What this means.** {explain.MEANING[cls]}", ""]

    if ob is not None:
        if c is not None and c.obligation != ob.id:
            # the run was found apart from the proof (bounded model checking):
            # the obligation below is only where the proof failed
            L += [f"## The first failing obligation of the proof, {ob.id}", "",
                  f"The counterexample in this report was not found from this obligation's "
                  f"model but by {_FOUND_BY.get(c.obligation, c.obligation)}; this is "
                  f"where the proof itself failed.", ""]
        else:
            L += [f"## The failing obligation {ob.id}", ""]
        L += [f"- **Rule:** `{ob.rule}`", f"- **Status:** {res.status}"
              + (f" ({res.reason})" if res.reason else ""),
              f"- **Branch taken:** {_code(ob.branch)}"]
        if ob.note:
            L.append(f"- **Note:** {ob.note}")
        if ob.failure:
            L.append(f"- **The rule did not apply:** {ob.failure}")
        if c is not None:
            L.append(f"- **Counterexample:** "
                     + ("a real counterexample" if c.genuine else
                        "a counterexample to the obligation, not a confirmed run")
                     + f": {c.explanation}")
        L.append("")
        if ob.hypotheses:
            L += ["Hypotheses (in .kyx notation; `x_1`, `x_2`, ... are later values of `x` "
                  "the proof introduced):", ""]
            L += [f"{i}. {_code(printer.formula(h))}" for i, h in enumerate(ob.hypotheses, 1)]
            L.append("")
        if ob.goal is not None:
            L += ["Goal:", "", "```", printer.formula(ob.goal), "```", ""]
        if c is not None:
            L += _conjunct_lines(ob, _solver_model(r, res), c)

    if c is not None:
        L += _values_lines(r, res)
        L += _run_lines(r, ob, plots, plot_error)
    return "\n".join(L).rstrip() + "\n"


def _conjunct_lines(ob, model, c) -> List[str]:
    vals = explain.goal_conjuncts(ob.goal, model)
    if not vals:
        return []
    L = ["Which conjunct of the goal fails under the solver's values (exact arithmetic):", ""]
    L += ["| conjunct | left | right | holds |", "|---|---:|---:|---|"]
    for v in vals:
        holds = {True: "yes", False: "**no**", None: "not computable exactly"}[v.value]
        L.append(f"| {_md_cell(_code(v.text))} | {_md_cell(v.sides[0])} | "
                 f"{_md_cell(v.sides[1])} | {holds} |")
    L.append("")
    if c.violated:
        L += [f"Along the replayed run, the conjunct that fails is {_code(c.violated)}.", ""]
    return L


def _value_table(values, roles) -> List[str]:
    L = ["| name | exact | decimal | role |", "|---|---:|---:|---|"]
    for k, v in values:
        L.append(f"| `{k}` | {_md_cell(v.exact)} | {_md_cell(v.decimal)} | "
                 f"{roles.get(k, '')} |")
    return L + [""]


def _values_lines(r: EntryResult, res) -> List[str]:
    c = r.counterexample
    ob = res.obligation if res is not None else None
    model = _solver_model(r, res)
    L = []
    if tuple(model) != tuple(c.state):
        # a replayed run refuted the entry: its start is the counterexample
        names = [k for k, _ in c.state]
        L += ["## The counterexample", "",
              "The initial state of the real run (it satisfies the Problem's assumptions):", ""]
        L += _value_table(c.state, _roles(ob, names, c.initial, c.durations, True))
        final = getattr(c, "final", ())
        if final:
            L += ["The violating state, re-checked rigorously (exact values, or intervals "
                  "with outward rounding):", "",
                  "| name | value |", "|---|---|"]
            L += [f"| `{k}` | {_md_cell(v)} |" for k, v in final] + [""]
        durations = tuple(fc.duration for fc in ob.flow_checks) if ob is not None else ()
        initial = tuple(k for k, _ in model if not re.search(r"_\d+$", k))
    else:
        durations, initial = c.durations, c.initial
    names = [k for k, _ in model]
    run_start = c.genuine and tuple(model) == tuple(c.state) and _model_is_run_start(c)
    L += [f"## The solver's values" + (f" for {ob.id}" if ob is not None else ""), ""]
    L += _value_table(model, _roles(ob, names, initial, durations, run_start))
    return L


def _run_lines(r: EntryResult, ob, plots, plot_error) -> List[str]:
    c = r.counterexample
    tr = c.run
    L = ["## The replayed run", ""]
    if tr is None or not tr.points:
        L += ["No run was replayed: " + explain.replay_explanation(c) + ".", ""]
        return L
    program = ob.replay.program if ob is not None and ob.replay is not None else None
    flows, inputs = explain.flowing(program), explain.controlled(program)
    L += [f"The branch {_code(ob.branch) if ob is not None else ''} run with the true dynamics "
          f"(status: {tr.status}{'; ' + tr.message if tr.message else ''}); "
          f"{len(tr.points)} recorded states over {tr.points[-1].time:.6g} time units.", ""]
    start = explain.start_state(tr)
    order = [k for k in flows + inputs if k in dict(start)]
    order += [k for k, _ in start if k not in order]
    L += ["**Start state of the run** (its first state, not the obligation's model):", "",
          "| name | value | decimal | kind |", "|---|---:|---:|---|"]
    for k in order:
        v = dict(start)[k]
        kind = ("flows" if k in flows else "set by the controller" if k in inputs
                else "constant or unchanged")
        L.append(f"| `{k}` | {explain.show(v, 12)} | {explain.decimal(v)} | {kind} |")
    L.append("")
    ds = explain.decisions(tr, ob.branch if ob is not None else "")
    if ds:
        L += ["**Decisions taken:**", ""] + [f"{i}. {d}" for i, d in enumerate(ds, 1)] + [""]
    ss = explain.slacks(ob) if ob is not None else []
    v = explain.first_violation(tr, ss)
    if v is not None:
        env = dict(tr.points[v.index].state)
        vals = ", ".join(f"{k} = {explain.show(env[k])}" for k in order[:8] if k in env)
        L += [f"**First violation:** {_code(v.text)} at t = {v.time:.6g} ({vals}).", ""]
    else:
        L += ["**No violation** of the invariant or postcondition at any state where the run "
              "can stop.", ""]
    fin = tr.points[-1].state
    L += ["**Final state:** " + ", ".join(f"{k} = {explain.show(x)}" for k, x in fin
                                          if k in flows + inputs or k in order[:8]), ""]
    skipped = explain.unplotted(ob) if ob is not None else []
    if skipped:
        L += ["Not plotted (no comparison): " + ", ".join(_code(s) for s in skipped), ""]
    if plot_error:
        L += [f"The plots could not be drawn: {plot_error}", ""]
    for title, name, caption in plots:
        L += [f"### {title}", "", f"![{title}]({name})", "", caption, ""]
    return L


def _proof_record(r: EntryResult) -> str:
    """How a proved entry was proved: obligations, solvers, seed, timeout."""
    used = [o for o in r.obligations if o.used]
    solvers = sorted({o.solver for o in used if o.solver})
    limit = f"{r.timeout:g} s" if r.timeout is not None else "not recorded"
    return (f"{len(used)} obligations by {', '.join(solvers) or 'no solver'}, seed {r.seed}, "
            f"timeout {limit} per obligation")


def index_markdown(results: Sequence[EntryResult], names: Sequence[str]) -> str:
    counts: Dict[str, int] = {}
    for r in results:
        counts[str(r.verdict)] = counts.get(str(r.verdict), 0) + 1
    L = ["# drillsmt report", "",
         f"{len(results)} entries: " + ", ".join(f"{n} {v}" for v, n in sorted(counts.items()))
         + ". Entries that are not proved link to a report with the failing obligation, the "
           "solver's values and plots of the replayed run.", "",
         "Sanity (is a proof vacuous?) is computed for proved entries; a flagged item is "
         "listed under the table.", "",
         "| file | entry | verdict | classification | sanity | report |",
         "|---|---|---|---|---|---|"]
    flagged = []
    for r, base in zip(results, names):
        cls = explain.classification(r)
        link = f"[report]({base}.md)" if r.verdict != Verdict.PROVED else \
            f"proved: no report; {_proof_record(r)}"
        sane = "-" if r.sanity is None else _md_cell(sanity_summary(r.sanity))
        L.append(f"| `{_md_cell(r.file)}` | {_md_cell(r.entry or '')} | `{r.verdict}` | "
                 f"{cls} | {sane} | {link} |")
        if r.sanity is not None:
            flagged += [(r, i) for i in r.sanity.items if i.status != "ok"]
    if flagged:
        L += ["", "## Sanity findings", ""]
        for r, i in flagged:
            L.append(f"- **{i.status}** ({_md_cell(r.entry or r.file)}): {i.check} "
                     f"`{_md_cell(i.what)}` on `{_md_cell(i.where)}`: {_md_cell(i.explanation)}")
    return "\n".join(L) + "\n"


# -------------------------------------------------------------- plots
VIOLATION = "#d62728"


def _figure(nrows: int, title: str, row: float = 2.3):
    from matplotlib.figure import Figure      # lazily: only --report draws
    height = 1.2 + row * nrows
    fig = Figure(figsize=(9, height), dpi=100)
    axes = fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0]
    # fixed margins (in inches) instead of a layout engine: as readable, and
    # drawing takes half the time
    top, bottom, gap = 0.85, 0.55, 0.7            # inches: suptitle, time axis, between
    axes_h = (height - top - bottom - (nrows - 1) * gap) / nrows
    fig.subplots_adjust(left=0.8 / 9, right=1 - 0.25 / 9, top=1 - top / height,
                        bottom=bottom / height, hspace=gap / axes_h)
    fig.suptitle(title, fontsize=11, y=1 - 0.1 / height, va="top")
    return fig, axes


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    return buf.getvalue()


def _mark_violation(ax, v, label=True):
    """The first violation as a dotted vertical line (labelled, or with
    ``label`` as its text when a string)."""
    if v is not None:
        text = label if isinstance(label, str) else \
            f"first violation ({v.text}), t = {v.time:.4g}" if label else None
        ax.axvline(v.time, color=VIOLATION, linestyle=":", linewidth=1.5, label=text)


def _time_axis(axes, t_end: float) -> None:
    """Time from just before 0, so that the controller's jumps at t = 0 and
    a violation at once stay visible off the frame."""
    span = max(t_end, 1e-9)
    axes[-1].set_xlabel("time")
    axes[-1].set_xlim(-0.02 * span, span * 1.01)


def _wrap(s: str, width: int = 95) -> str:
    return "\n".join(textwrap.wrap(s, width, break_long_words=False)) or s


def _plots(r: EntryResult):
    """(key, title, caption, png bytes) for each plot of the replayed run."""
    c = r.counterexample
    tr = c.run
    res = explain.failing(r)
    ob = res.obligation if res is not None else None
    program = ob.replay.program if ob is not None and ob.replay is not None else None
    flows = explain.flowing(program)
    inputs = explain.controlled(program)
    ss = explain.slacks(ob) if ob is not None else []
    v = explain.first_violation(tr, ss)
    cls = explain.classification(r)
    head = f"{r.entry or r.file}\n{cls}"
    out = []
    t_end = tr.points[-1].time
    if flows:
        out.append(("state", "Flowing variables over time", _state_caption(flows, ob, v),
                    _state_plot(tr, flows, ob, _solver_model(r, res), v, head, cls, t_end)))
    if ss:
        out.append(("slack", "Invariant and postcondition slack",
                    "Each conjunct `L <= R` of the loop invariant and the postcondition, "
                    "plotted as its slack `R - L` (`L - R` for `>=`, `-|L - R|` for `=`): "
                    "below zero (red) the conjunct is violated"
                    + ("; a conjunct `L != R` as `|L - R|`, violated where it touches 0"
                       if any(s.distance for s in ss) else "") + "."
                    + (f" The dotted line marks the first violation at a state where the run "
                       f"can stop, t = {v.time:.6g} ({_code(v.text)})." if v else
                       " It stays at or above zero wherever the run can stop."),
                    _slack_plot(tr, ss, v, head, t_end)))
    shown = [x for x in inputs if any(x in dict(p.state) for p in tr.points)]
    if shown:
        out.append(("inputs", "Controlled inputs",
                    "Values the controller sets (`:=`, `:= *`) and the ODE leaves unchanged, "
                    "as steps; the jumps at a single instant are the controller's "
                    "assignments before the flow.",
                    _inputs_plot(tr, shown, program, v, head, t_end)))
    return out


def _state_caption(flows, ob, v) -> str:
    bs = explain.bounds(ob) if ob is not None else []
    s = "Every variable an ODE of the branch changes, over the run's time."
    if bs:
        s += " Dashed: bounds from the invariant, postcondition or evolution domain (" + \
             ", ".join(_code(b.formula) for b in bs) + ")."
    if v:
        s += f" Dotted red: the first violation, t = {v.time:.6g}."
    return s


def _state_plot(tr, flows, ob, model, v, head, cls, t_end) -> bytes:
    import numpy as np
    fig, axes = _figure(len(flows), head)
    bs = explain.bounds(ob) if ob is not None else []
    solver = explain.solver_flow_state(ob, model, tr) if cls != explain.GENUINE else {}
    for ax, x in zip(axes, flows):
        ts, vs = tr.series(x)
        ax.plot(ts, vs, color="#1f77b4", linewidth=1.8, label=x)
        for b in (b for b in bs if b.var == x):
            bt, bv = explain.series(tr, b.term)
            if not len(bv):
                continue
            kind = "upper" if b.upper else "lower"
            if np.ptp(bv) <= 1e-12 * (1 + abs(bv[0])):
                lab = f"{b.text} = {explain.show(bv[0])}" if b.text != explain.show(bv[0]) \
                    else b.text
                ax.axhline(bv[0], color="#555555", linestyle="--", linewidth=1.2,
                           label=f"{kind} bound {lab}  ({b.formula})")
            else:
                ax.plot(bt, bv, color="#555555", linestyle="--", linewidth=1.2,
                        label=f"{kind} bound {b.text}  ({b.formula})")
            cross = _crossing(tr, x, b)
            if cross is not None:
                ax.plot([cross[0]], [cross[1]], "o", color=VIOLATION, markersize=6,
                        label=f"{x} crosses {b.text} at t = {cross[0]:.4g}")
        if x in solver:
            st, sv = solver[x]
            ax.plot([st], [sv], "x", color="#9467bd", markersize=9, markeredgewidth=2,
                    label=f"countermodel of {ob.id} ({ob.rule}): {x} = {explain.show(sv)}")
        _mark_violation(ax, v, label=ax is axes[0])
        ax.set_ylabel(x)
        ax.set_title(f"{x} over time", fontsize=10, loc="left")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    _time_axis(axes, t_end)
    return _png(fig)


def _crossing(tr, x, b) -> Optional[Tuple[float, float]]:
    """The first point where x is beyond bound b (beyond rounding)."""
    for p in tr.points:
        env = {k: float(val) for k, val in p.state}
        if x not in env:
            continue
        r = explain.term_value(b.term, env)
        if r is None:
            continue
        tol = explain.TOL * (abs(env[x]) + abs(r))
        if (b.upper and env[x] > r + tol) or (not b.upper and env[x] < r - tol):
            return p.time, env[x]
    return None


def _slack_plot(tr, ss, v, head, t_end) -> bytes:
    fig, axes = _figure(len(ss), head + " - slack (below 0: violated)")
    for ax, s in zip(axes, ss):
        ts, vs = explain.series(tr, s.term)
        ax.axhline(0, color="black", linewidth=0.8)
        if len(ts):
            ax.plot(ts, vs, color="#2ca02c", linewidth=1.8, label=s.term_text)
            ax.fill_between(ts, vs, 0, where=vs < 0, color=VIOLATION, alpha=0.3,
                            interpolate=True,
                            label="violated (below 0)" if (vs < 0).any() else None)
        first = explain.slack_violation(tr, s)
        if first is not None:
            ax.axvline(first, color=VIOLATION, linestyle=":", linewidth=1.5,
                       label=f"violated from t = {first:.4g}")
        elif v is not None:
            _mark_violation(ax, v, f"first violation (of {v.text}), t = {v.time:.4g}")
        what = "distance from violating" if s.distance else "slack of"
        ax.set_title(_wrap(f"{s.term_text}   ({what} {s.text}; "
                           f"{' and '.join(s.sources)})"), fontsize=10, loc="left")
        ax.set_ylabel("slack")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    _time_axis(axes, t_end)
    return _png(fig)


def _inputs_plot(tr, names, program, v, head, t_end) -> bytes:
    import numpy as np
    fig, axes = _figure(len(names), head + " - controlled inputs", row=1.6)
    read = explain.read_by_odes(program)
    for ax, x in zip(axes, names):
        ts, vs = tr.series(x)
        ax.plot(ts, vs, drawstyle="steps-post", color="#ff7f0e", linewidth=1.8, label=x)
        _mark_violation(ax, v, label=ax is axes[0])
        role = "input of the ODE" if x in read else "set by the controller, not read by the ODE"
        ax.set_title(f"{x} ({role})", fontsize=10, loc="left")
        ax.set_ylabel(x)
        lo, hi = (float(np.min(vs)), float(np.max(vs))) if len(vs) else (0.0, 1.0)
        pad = 0.1 * (hi - lo) if hi > lo else max(0.5, 0.1 * abs(hi))
        ax.set_ylim(lo - pad, hi + pad)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    _time_axis(axes, t_end)
    return _png(fig)
