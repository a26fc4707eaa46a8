"""The engine of ``python -m drillsmt bench`` (``commands.bench`` parses its
arguments): solver timings and the corpus scoreboard.

Every obligation of the models in encodings/ (and with ``--corpus DIR`` of
every archive there) goes to each available solver N times, through the
same hard-bounded worker processes as ``check``; the result is a table per
obligation and solver (median seconds, answer), totals per model and per
solver, ratios between solvers, the ``check all`` wall time against the
Python import floor, and a PNG plot, written as Markdown and JSON under
benchmarks/results/ with the solver versions and seeds. With ``--corpus``
it also checks every archive there and counts verdicts per file, flagging
each verdict that contradicts the folder's SOURCES.md (a ``proved`` entry
in a file known not valid, a ``refuted`` one in a file known valid).

Exit codes: 0 done, no contradiction and no disagreement; 1 some solvers
disagree on an obligation or a verdict contradicts SOURCES.md; 2 usage
error or an unwritable output folder. This module measures and reports;
it decides no verdict (``checker`` does).
"""

from __future__ import annotations

import glob
import json
import os
import re
import statistics
import subprocess
import sys
import time
from typing import Dict, List, Optional

from . import checker
from . import options as opts
from .backends import solvers, worker, z3backend
from .errors import DrillsmtError
from .frontend.elaborate import elaborate
from .frontend.parser import count_entries, parse_archive
from .logic.obligations import flatten
from .logic.rules import generate
from .results import Query

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENCODINGS = opts.ENCODINGS       # the checkout's models, or the installed ones
VERDICTS = ["proved", "refuted", "unproved", "unknown", "unsupported", "error"]


def queries_of(path: str):
    """[(entry, obligation id, rule, Query)] of every entry of ``path`` that
    elaborates (others are skipped: the scoreboard reports them)."""
    try:
        text = checker.read_text(path)
        archive = parse_archive(text, path)
    except DrillsmtError:
        return []
    out = []
    for entry in archive.entries:
        try:
            model = elaborate(entry, path, text, archive.shared_definitions)
            goals = generate(model)
        except Exception:       # unsupported or an error: the scoreboard shows it
            continue
        session = z3backend.Session()
        for ob in flatten(goals):
            if ob.goal is None:
                continue
            q = session.query(ob.hypotheses, ob.goal)
            if isinstance(q, Query):
                out.append((entry.name, ob.id, ob.rule, q))
    return out


def time_queries(queries, names: List[str], repeats: int, timeout: float, pool) -> list:
    """Per query: {solver: {"median", "answer", "answers"}}."""
    items = [("solve", n, q, timeout) for _, _, _, q in queries for n in names
             for _ in range(repeats)]
    res = pool.run(items)
    out, k = [], 0
    for _ in queries:
        row = {}
        for n in names:
            rs = res[k:k + repeats]
            k += repeats
            answers = [r.status if r.status != "invalid" or not r.approximate
                       else "invalid~" for r in rs]
            row[n] = {"median": statistics.median(r.seconds for r in rs),
                      "answer": max(set(answers), key=answers.count), "answers": answers,
                      "reason": next((r.reason for r in rs if r.reason), "")}
        out.append(row)
    return out


def disagreements(rows, names) -> List[str]:
    """Obligations where one solver says valid (unsat) and another finds a
    model of the same query (``invalid``, or ``invalid~`` for a model that
    divides by zero or uses stand-ins: still a model)."""
    bad = []
    for r in rows:
        said = {n: r["times"][n]["answer"] for n in names}
        if "valid" in said.values() and {"invalid", "invalid~"} & set(said.values()):
            bad.append(f"{r['file']} {r['entry']} {r['id']}: {said}")
    return bad


def floor_ratio(runs: int = 3) -> dict:
    """Median wall seconds of ``check all`` and of ``import z3, sympy``,
    interleaved (same noise for both)."""
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmds = {"floor": [sys.executable, "-c", "import z3, sympy"],
            "check all": [sys.executable, "-m", "drillsmt", "check", "all"]}
    got: Dict[str, list] = {k: [] for k in cmds}
    for _ in range(runs):
        for k, cmd in cmds.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
            got[k].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in got.items()}
    return {"floor_s": med["floor"], "check_all_s": med["check all"],
            "ratio": med["check all"] / med["floor"], "runs": runs}


def expectations(folder: str) -> Dict[str, str]:
    """{file name: "valid" | "invalid"} from the folder's SOURCES.md: a
    bullet saying NOT valid names the invalid files; one saying "every
    entry is valid" names valid ones, and where it also speaks of the
    tutorials and case studies, every file not named as invalid is valid."""
    path = os.path.join(folder, "SOURCES.md")
    try:
        text = open(path, encoding="utf-8").read()
    except OSError:
        return {}
    files = [os.path.basename(f) for f in sorted(glob.glob(os.path.join(folder, "*.kyx")))]

    def named(line):
        ns = re.findall(r"`([^`]+\.kyx)`", line)
        return [f for f in files if any(f == n or f.endswith("-" + n) for n in ns)]
    # bullets ("- ..." with their continuation lines), whitespace normalised
    bullets: List[str] = []
    for line in text.splitlines():
        if line.lstrip().startswith("- "):
            bullets.append(line.strip()[2:])
        elif line.strip() and bullets and line.startswith(" "):
            bullets[-1] += " " + line.strip()
        else:
            bullets.append("")
    bullets = [" ".join(b.split()) for b in bullets if b]
    out: Dict[str, str] = {}
    catch_all = False
    for line in bullets:
        if "NOT valid" in line:
            for f in named(line):
                out[f] = "invalid"
    for line in bullets:
        if "every entry is valid" in line:
            for f in named(line):
                out.setdefault(f, "valid")
            catch_all |= "tutorial" in line or "case stud" in line
    # a folder-wide sentence outside the bullets (keymaerax-more's SOURCES.md)
    catch_all |= re.search(r"every entry here is valid", text, re.I) is not None
    if catch_all:
        for f in files:
            out.setdefault(f, "valid")
    return out


def scoreboard(folder: str, timeout: float, only=None, deadline: float = 0.0) -> dict:
    """Verdict counts per file of ``folder`` (``only``: just these file
    names) and contradictions with its SOURCES.md."""
    expect = expectations(folder)
    rows, flags = [], []
    failing: Dict[str, int] = {}
    for f in sorted(glob.glob(os.path.join(folder, "*.kyx"))):
        name = os.path.basename(f)
        if only is not None and name not in only:
            continue
        t0 = time.perf_counter()
        rs = checker.check_file(f, timeout, options=checker.Options(deadline=deadline))
        counts = {v: 0 for v in VERDICTS}
        for r in rs:
            counts[str(r.verdict)] += 1
            bad = (expect.get(name) == "invalid" and str(r.verdict) == "proved") or \
                  (expect.get(name) == "valid" and str(r.verdict) == "refuted")
            if bad:
                flags.append(f"{name}: {r.entry}: {r.verdict}, but SOURCES.md says the file "
                             f"is {expect[name]}")
            if str(r.verdict) in ("unproved", "unknown"):
                # the rule of the first obligation that stopped the proof
                first = next((o for o in r.obligations if o.used and o.status != "valid"), None)
                if first is not None:
                    key = f"{first.obligation.rule} ({first.status})"
                    failing[key] = failing.get(key, 0) + 1
        try:
            parsed = count_entries(checker.read_text(f), f)[0]
        except DrillsmtError:       # unreadable: none parsed
            parsed = 0
        rows.append({"file": name, "entries": len(rs), "parsed": parsed, **counts,
                     "seconds": time.perf_counter() - t0, "expected": expect.get(name, "")})
    return {"folder": folder, "rows": rows, "contradictions": flags, "timeout": timeout,
            "failing_rules": dict(sorted(failing.items(), key=lambda kv: -kv[1]))}


def _table_md(rows, names) -> List[str]:
    lines = ["| file | entry | obligation | rule | " + " | ".join(f"{n} s | {n}" for n in names)
             + " |", "|---|---|---|---|" + "---:|---|" * len(names)]
    for r in rows:
        cells = " | ".join(f"{r['times'][n]['median']:.4f} | {r['times'][n]['answer']}"
                           for n in names)
        lines.append(f"| {r['file']} | {r['entry'][:40]} | {r['id']} | {r['rule']} | {cells} |")
    return lines


def _totals(rows, names, key) -> dict:
    out: Dict[str, dict] = {}
    for r in rows:
        t = out.setdefault(r[key], {n: {"seconds": 0.0, "valid": 0, "invalid": 0,
                                        "unknown": 0} for n in names})
        for n in names:
            x = r["times"][n]
            t[n]["seconds"] += x["median"]
            a = x["answer"].rstrip("~")
            t[n][a if a in ("valid", "invalid") else "unknown"] += 1
    return out


def _plot(rows, names, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    order = sorted(range(len(rows)), key=lambda i: rows[i]["times"][names[0]]["median"])
    fig, ax = plt.subplots(figsize=(10, 5))
    for n in names:
        ax.plot(range(len(order)), [max(rows[i]["times"][n]["median"], 1e-5) for i in order],
                ".", markersize=3, label=n)
    ax.set_yscale("log")
    ax.set_xlabel(f"obligation (sorted by {names[0]} time)")
    ax.set_ylabel("median solver seconds")
    ax.set_title("drillsmt bench: per-obligation solver time")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args) -> int:
    """Time, score and write; ``args`` has the attributes of the command's
    arguments (``commands.bench``). Returns the exit code."""
    names = solvers.available()
    for n in solvers.NAMES:
        if n not in names:
            print(f"bench: skipping {n}: {solvers.missing(n)}", file=sys.stderr)
    try:
        os.makedirs(args.out, exist_ok=True)
        probe = os.path.join(args.out, ".write-test")
        open(probe, "w").close()
        os.remove(probe)
    except OSError as e:
        print(f"drillsmt: error: cannot write to {args.out}: {e.strerror or e}", file=sys.stderr)
        return 2
    t_start = time.perf_counter()
    pool = worker.Pool(1)
    rows = []
    models = args.models or sorted(glob.glob(os.path.join(ENCODINGS, "*.kyx")))
    sets = [(f, args.repeats, "model") for f in models]
    if args.corpus:
        sets += [(f, 1, "corpus") for f in sorted(glob.glob(os.path.join(args.corpus,
                                                                         "*.kyx")))]
    budget = getattr(args, "budget", None)      # --max-seconds (progress.Budget)
    skipped = []
    from .progress import Progress, shown
    bar = Progress(len(sets), "bench", shown())
    try:
        for f, reps, kind in sets:
            bar.step(0, os.path.basename(f))
            if budget is not None and budget.spent:
                skipped.append(os.path.basename(f))
                continue
            qs = queries_of(f)
            t0 = time.perf_counter()
            limit = budget.cap(args.timeout) if budget is not None else args.timeout
            times = time_queries(qs, names, reps, max(limit, 0.01), pool)
            bar.step()
            bar.note(f"bench: {os.path.basename(f)}: {len(qs)} obligations x {len(names)} "
                     f"solvers x {reps}: {time.perf_counter() - t0:.1f} s")
            for (entry, oid, rule, _), t in zip(qs, times):
                rows.append({"file": os.path.basename(f), "kind": kind, "entry": entry,
                             "id": oid, "rule": rule, "times": t})
    finally:
        pool.close()
        bar.close()
    spent = budget is not None and budget.spent
    board = scoreboard(args.corpus, 10.0, deadline=budget.deadline if budget else 0.0) \
        if args.corpus and not spent else None
    floor = None if args.no_floor or (budget is not None and budget.spent) else floor_ratio()
    undone = bool(skipped) or bool(args.corpus and board is None) \
        or (not args.no_floor and floor is None)
    if undone:
        print(f"bench: --max-seconds spent: not timed (reason: budget): "
              f"{', '.join(skipped) or 'nothing'}"
              f"{'' if board or not args.corpus else '; no corpus scoreboard'}"
              f"{'' if floor or args.no_floor else '; no import-floor ratio'}",
              file=sys.stderr)
    bad = disagreements(rows, names)
    per_model = _totals([r for r in rows if r["kind"] == "model"], names, "file")
    per_corpus = _totals([r for r in rows if r["kind"] == "corpus"], names, "file")
    per_solver = {n: sum(t[n]["seconds"] for t in per_model.values()) for n in names}
    doc = {"solvers": {n: {"version": solvers.versions()[n], "seed": solvers.seeds()[n]}
                       for n in names},
           "skipped": {n: solvers.missing(n) for n in solvers.NAMES if n not in names},
           "repeats": args.repeats, "timeout": args.timeout, "hard_grace": worker.GRACE,
           "per_model": per_model, "per_corpus_file": per_corpus,
           "per_solver_models_s": per_solver,
           "fastest_per_model": {m: min(names, key=lambda n: t[n]["seconds"])
                                 for m, t in per_model.items()},
           "ratios_to_z3": {n: (per_solver[n] / per_solver["z3"] if per_solver.get("z3") else None)
                            for n in names},
           "disagreements": bad, "check_all_vs_floor": floor, "corpus": board,
           "bench_seconds": time.perf_counter() - t_start, "obligations": rows,
           "machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]}}
    with open(os.path.join(args.out, "bench.json"), "w") as fh:
        json.dump(doc, fh, indent=1)
    md = _markdown(doc, names, rows)
    with open(os.path.join(args.out, "bench.md"), "w") as fh:
        fh.write("\n".join(md) + "\n")
    if not args.no_plot and rows:
        _plot(rows, names, os.path.join(args.out, "bench.png"))
    print("\n".join(md[:md.index("## Every obligation")]))
    flags = board["contradictions"] if board else []
    for b in bad:
        print(f"DISAGREEMENT: {b}", file=sys.stderr)
    for c in flags:
        print(f"CONTRADICTION: {c}", file=sys.stderr)
    if bad or flags:
        return 1
    return 3 if undone else 0


def _markdown(doc, names, rows) -> List[str]:
    md = ["# drillsmt bench", "",
          "Solvers: " + ", ".join(f"{n} {doc['solvers'][n]['version']} (seed "
                                  f"{doc['solvers'][n]['seed']})" for n in names)
          + "".join(f"; {n} skipped ({why})" for n, why in doc["skipped"].items()),
          f"Median of {doc['repeats']} runs per obligation on the models (1 on the corpus); "
          f"hard limit {doc['timeout']:g} s per query (+{doc['hard_grace']:g} s grace); "
          f"bench took {doc['bench_seconds']:.0f} s.", "",
          "## Per model: solver seconds (sum of medians) and answers (valid/invalid/unknown)", "",
          "| model | " + " | ".join(names) + " | fastest |", "|---|" + "---:|" * len(names)
          + "---|"]
    for m, t in doc["per_model"].items():
        md.append(f"| {m} | " + " | ".join(
            f"{t[n]['seconds']:.3f} ({t[n]['valid']}/{t[n]['invalid']}/{t[n]['unknown']})"
            for n in names) + f" | {doc['fastest_per_model'][m]} |")
    md.append("| **total** | " + " | ".join(f"{doc['per_solver_models_s'][n]:.3f}"
                                            for n in names) + " | |")
    md += ["", "Ratio to z3 (total over the models): " + ", ".join(
        f"{n} {r:.2f}x" for n, r in doc["ratios_to_z3"].items() if r is not None), ""]
    if doc["per_corpus_file"]:
        md += ["## Corpus obligations: solver seconds and answers", "",
               "| file | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
        for m, t in doc["per_corpus_file"].items():
            md.append(f"| {m} | " + " | ".join(
                f"{t[n]['seconds']:.2f} ({t[n]['valid']}/{t[n]['invalid']}/{t[n]['unknown']})"
                for n in names) + " |")
        md.append("")
    md += ["Disagreements (unsat for one solver, a model of the same query from another): "
           + (str(len(doc["disagreements"])) if doc["disagreements"] else "none"), ""]
    md += [f"- {b}" for b in doc["disagreements"]]
    f = doc["check_all_vs_floor"]
    if f:
        md += [f"`check all` wall {f['check_all_s']:.3f} s against the import floor "
               f"{f['floor_s']:.3f} s: {f['ratio']:.2f}x (median of {f['runs']}, interleaved)", ""]
    b = doc["corpus"]
    if b:
        md += ["## Corpus scoreboard (check, z3, timeout 10 s per obligation)", "",
               "| file | expected | entries | parsed | " + " | ".join(VERDICTS) + " | seconds |",
               "|---|---|---:|---:|" + "---:|" * len(VERDICTS) + "---:|"]
        tot = {v: 0 for v in VERDICTS + ["entries", "parsed", "seconds"]}
        for r in b["rows"]:
            md.append(f"| {r['file']} | {r['expected']} | {r['entries']} | {r['parsed']} | "
                      + " | ".join(str(r[v]) for v in VERDICTS) + f" | {r['seconds']:.1f} |")
            for k in tot:
                tot[k] += r[k]
        md.append(f"| **total** | | {tot['entries']} | {tot['parsed']} | "
                  + " | ".join(str(tot[v]) for v in VERDICTS) + f" | {tot['seconds']:.1f} |")
        md += ["", "Contradictions with SOURCES.md: "
               + (str(len(b["contradictions"])) if b["contradictions"] else "none"), ""]
        md += [f"- {c}" for c in b["contradictions"]]
        md += ["", "Where unproved/unknown entries stop (rule of the first obligation not "
               "valid: entries):", ""]
        md += [f"- {k}: {v}" for k, v in b["failing_rules"].items()] + [""]
    md += ["## Every obligation", ""] + _table_md(rows, names)
    return md
