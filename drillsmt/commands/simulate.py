"""``python -m drillsmt simulate FILE``: run a model with concrete parameters.

What it is for: an engineer wants to see the controller at work with
realistic numbers (encodings/parameters.toml): how deep the drill goes, how
close it comes to d, when the guards switch the inputs off. This module
runs the Problem's program from the parameter set's initial state with a
plausible controller (``dynamics.simulate.Policy``: each ``x := *`` first
takes the set's input value, alternatives are tried in the order written,
every ODE runs until its domain ends or for ``--duration``), prints what
happened and, with ``--plot``, draws it.

What it must never do: decide or change a verdict. A simulation is one run
in floating point; "the postcondition held in simulation" proves nothing
and is said as such.

Exit codes: 0 the postcondition held in the simulated run; 1 it failed
there; 2 usage error or unreadable input or parameters.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Optional

from . import common

# numpy, scipy and mpmath come with the simulator: imported when a run is
# made, so that the other commands do not pay for them at start-up


EXIT_OK, EXIT_VIOLATED = 0, 1


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("simulate", help="run a model with concrete parameters "
                                               "(encodings/parameters.toml) and plot it")
    p.add_argument("file", metavar="FILE", help="a .kyx archive")
    p.add_argument("--entry", metavar="NAME", help="the entry to run (default: the first)")
    p.add_argument("--params", default=None, metavar="TOML",
                   help="parameter file (default encodings/parameters.toml)")
    p.add_argument("--set", dest="set_name", metavar="TABLE",
                   help="its table to use (default: the one giving every constant)")
    p.add_argument("--iterations", type=int, default=100, metavar="N",
                   help="loop iterations to run (default 100)")
    p.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                   help="longest flow per iteration (default: until the domain ends, "
                        "at most 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the controller's random "
                                                       "fallback values (default 0)")
    p.add_argument("--plot", metavar="PNG", help="write a plot of the run")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    return p


def run_model(model, pset, iterations: int, duration: Optional[float],
              seed: int = 0):
    """One simulated run of ``model``'s Problem program with ``pset`` (a
    ``dynamics.parameters.ParameterSet``)."""
    from ..dynamics.arith import NotSimulable
    from ..dynamics.simulate import PLOT_POINTS, Policy, Simulator, problem_parts
    parts = problem_parts(model.problem)
    if parts is None:
        raise NotSimulable("the Problem is not of the form assumptions -> [program] post")
    _, program, _ = parts
    policy = Policy(inputs=dict(pset.inputs), seed=seed, max_duration=duration,
                    iterations=iterations)
    sim = Simulator(policy, 10.0, fast=True)
    # a long run keeps fewer states per flow: enough to plot, not 120 each
    sim.plot_points = max(8, min(PLOT_POINTS, 40000 // iterations))
    return sim.run(program, pset.values(), iterations)


def summary(model, pset, trace) -> dict:
    """What a reader wants to know about one run, as plain data."""
    from ..dynamics.arith import fformula
    from ..dynamics.search import robustness
    from ..dynamics.simulate import DOMAIN_TOL, problem_parts
    from ..frontend import printer
    from ..frontend.walk import conjuncts
    assumptions, _, post = problem_parts(model.problem)
    start = {k: float(v) for k, v in pset.values().items()}
    out: dict = {
        "parameters": pset.name,
        "iterations": trace.iterations,
        "status": trace.status,
        "message": trace.message,
        "time": trace.points[-1].time if trace.points else 0.0,
        "assumptions_hold": bool(robustness(assumptions, start) >= 0),
        "final": {k: float(v) for k, v in trace.final.items() if k in model.state_vars},
    }
    ends = [p for p in trace.points if p.end]
    closest = []
    for c in conjuncts(post):
        vals = [(robustness(c, {k: float(v) for k, v in p.state}), p.time) for p in ends]
        vals = [v for v in vals if not math.isnan(v[0])]
        if vals:
            m, at = min(vals)
            # held up to rounding: the same reading as the simulator's tests
            held = all(bool(fformula(c, {k: float(v) for k, v in p.state}, DOMAIN_TOL))
                       for p in ends)
            closest.append({"conjunct": printer.formula(c), "min_slack": m, "at": at,
                            "held": held})
    out["closest"] = closest
    out["post_held"] = all(c["held"] for c in closest)
    if "pos" in out["final"]:
        poss = [float(dict(p.state)["pos"]) for p in trace.points if "pos" in dict(p.state)]
        out["max_pos"] = max(poss)
    return out


def _text(path: str, s: dict) -> str:
    lines = [f"{path}: simulated with [{s['parameters']}]: {s['iterations']} iterations, "
             f"{s['time']:.6g} time units ({s['status']})"]
    if s["message"]:
        lines.append(f"   {s['message']}")
    if not s["assumptions_hold"]:
        lines.append("   warning: the parameter set does not satisfy the Problem's assumptions")
    fin = s["final"]
    shown = ", ".join(f"{k} = {fin[k]:.6g}" for k in sorted(fin))
    lines.append(f"   final state: {shown}")
    if "max_pos" in s:
        lines.append(f"   deepest pos = {s['max_pos']:.6g}")
    for c in s["closest"]:
        lines.append(f"   closest approach of `{c['conjunct']}`: slack {c['min_slack']:.3g} "
                     f"at t = {c['at']:.6g}" + ("" if c["held"] else "  (VIOLATED)"))
    lines.append("   the postcondition held at every state the run could stop in "
                 "(in floating point: a simulation, not a proof)" if s["post_held"] else
                 "   the postcondition FAILED in this simulated run (replay it with "
                 "`check` to see whether the failure is real)")
    return "\n".join(lines)


def plot(model, trace, path: str) -> None:
    """Position against d, the postcondition's slack, the inputs: one PNG."""
    import io
    import numpy as np
    from matplotlib.figure import Figure
    from ..dynamics.flows import inputs_of
    from ..dynamics.search import robustness
    from ..dynamics.simulate import problem_parts
    from ..frontend import printer
    from ..frontend.walk import conjuncts
    from ..report import atomic_write

    _, program, post = problem_parts(model.problem)
    consts = set(model.constants)
    flowing = sorted({x for f in trace.flows for x, _ in f.ode.eqs} - {"t"})
    # the controlled inputs: what the flows read that is not a constant
    inputs = sorted({n for f in trace.flows for n in inputs_of(f.ode)} - consts)
    rows = len(flowing) + 1 + len(inputs)
    fig = Figure(figsize=(9, 2.4 * rows), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    ts = np.array([p.time for p in trace.points])
    env = [{k: float(v) for k, v in p.state} for p in trace.points]
    for ax, x in zip(axes, flowing):
        ax.plot(ts, [e.get(x, np.nan) for e in env], lw=1.2, label=x)
        if x == "pos" and "d" in env[0]:
            ax.axhline(env[0]["d"], color="red", ls="--", lw=1, label="d (nerve)")
        ax.set_ylabel(x)
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    ax = axes[len(flowing)]
    for c in conjuncts(post):
        ax.plot(ts, [robustness(c, e) for e in env], lw=1.2, label=printer.formula(c))
    ax.axhline(0, color="red", lw=0.8)
    ax.set_ylabel("slack")
    ax.set_title("postcondition slack (below 0: violated)", fontsize=9)
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    for ax, n in zip(axes[len(flowing) + 1:], inputs):
        ax.step(ts, [e.get(n, np.nan) for e in env], where="post", lw=1.2, color="tab:purple")
        ax.set_ylabel(n)
        ax.set_title(f"input {n} (set by the controller)", fontsize=9)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time")
    fig.suptitle(f"{model.name if hasattr(model, 'name') else ''} simulated "
                 f"({trace.iterations} iterations)", fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    atomic_write(path, buf.getvalue())


def run(args) -> int:
    if args.iterations < 1:
        return common.error("--iterations must be at least 1")
    if args.duration is not None and not args.duration > 0:
        return common.error("--duration must be positive")
    from ..dynamics import parameters as params
    from ..dynamics.arith import NotSimulable
    pfile = args.params or params.DEFAULT_FILE
    try:
        [model] = common.models(args.file, args.entry, first=True)
        pset = params.for_model(model.constants, params.load(pfile), args.set_name, pfile)
        trace = run_model(model, pset, args.iterations, args.duration, args.seed)
        s = summary(model, pset, trace)
        if args.plot:
            plot(model, trace, args.plot)
    except (common.DrillsmtError, NotSimulable) as e:
        return common.error(e)
    except OSError as e:
        return common.os_error(e)
    code = EXIT_OK if s["post_held"] else EXIT_VIOLATED
    try:
        if args.json:
            s["file"] = args.file
            s["trace"] = [{"time": p.time, "state": {k: float(v) for k, v in p.state},
                           "label": p.label} for p in trace.points]
            print(json.dumps(s, sort_keys=True))
        else:
            print(_text(args.file, s))
            if args.plot:
                print(f"   plot: {args.plot}")
    except BrokenPipeError:             # piped into head & co.
        return common.broken_pipe(code)
    return code
