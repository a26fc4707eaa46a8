"""Model 4's check against model 5's exact-drift guard, simulated side by side.

    python benchmarks/drift_compare.py [--periods N] [--plot PNG] [--json OUT]

Both models run from encodings/parameters.toml ([drill], its initial state)
under the same plausible controller: each ``x := *`` asks for the table's
nominal input first (wob = 20 N, u = 0.03 N*m), then 0; alternatives in the
order written (so: both inputs on if the check allows it, else keep the
weight on bit and switch the motor off, else the reverse, else coast); each
flow runs until its domain ends (t = T, or w = 0). This is
``dynamics.simulate.Policy`` with no random fallback values (``tries=0``),
so that the two runs take the same decision whenever both checks allow it.
Prints, per model: how long the inputs stay on (both on until the first
period the check reduces them; and the total time each is on), the depth
after the same number of periods, and the closest approach to d (and of
the stopping margin h = d - pos - a2*Jr*w/c); writes one PNG (pos and h
over time, both runs; default docs/drift.png) and the numbers as JSON
(default benchmarks/results/drift_compare.json). docs/drift.md reports
one run.

Floating-point simulation (the fast closed-form simulator): these are
measurements of one run, not proofs; the proofs are in the .kyx files.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, HERE)

from drillsmt.commands.common import models as _models    # noqa: E402
from drillsmt.dynamics import parameters as params          # noqa: E402
from drillsmt.dynamics.simulate import Policy, Simulator, problem_parts  # noqa: E402

MODELS = {"model 4 (paper's check)": os.path.join(HERE, "encodings", "4-time-triggered.kyx"),
          "model 5 (exact drift)": os.path.join(HERE, "encodings", "5-exact-drift.kyx")}


def simulate(path, periods):
    [m] = _models(path, first=True)
    pset = params.for_model(m.constants, params.load())
    _, program, _ = problem_parts(m.problem)
    policy = Policy(inputs=dict(pset.inputs), tries=0, iterations=periods)
    sim = Simulator(policy, 10.0, fast=True)
    sim.plot_points = 4
    t0 = time.perf_counter()
    trace = sim.run(program, pset.values(), periods)
    return m, pset, trace, time.perf_counter() - t0


def measure(m, pset, trace) -> dict:
    k = {n: float(v) for n, v in pset.constants}
    nominal = {n: float(v) for n, v in pset.inputs}
    d, stop = k["d"], k["a2"] * k["Jr"] / k["c"]
    both_on_until = None
    at_reduction = None
    last_on = 0.0
    on = {"wob": 0.0, "u": 0.0, "either": 0.0}
    t = 0.0
    for f in trace.flows:
        s = {n: float(v) for n, v in f.start}
        if both_on_until is None and not (s["wob"] == nominal["wob"] and s["u"] == nominal["u"]):
            both_on_until = t
            at_reduction = (s["pos"], d - s["pos"] - stop * s["w"])
        if s["wob"] > 0 or s["u"] > 0:
            last_on = t + f.duration
        for n in ("wob", "u"):
            if s[n] > 0:
                on[n] += f.duration
        if s["wob"] > 0 or s["u"] > 0:
            on["either"] += f.duration
        t += f.duration
    pts = [{n: float(v) for n, v in p.state} for p in trace.points]
    gap = min(d - p["pos"] for p in pts)
    margin = min(d - p["pos"] - stop * p["w"] for p in pts)
    fin = trace.final
    return {"entry": m.name, "periods": trace.iterations, "status": trace.status,
            "time": t, "both_inputs_on_until": both_on_until if both_on_until is not None else t,
            "wob_on": on["wob"], "u_on": on["u"], "inputs_on": on["either"],
            "last_input_off": last_on,
            "pos_at_first_reduction": at_reduction[0] if at_reduction else None,
            "margin_at_first_reduction": at_reduction[1] if at_reduction else None,
            "final_pos": float(fin["pos"]), "final_w": float(fin["w"]),
            "closest_to_d": gap, "min_margin": margin, "d": d}


def plot(runs, path):
    import io
    import numpy as np
    from matplotlib.figure import Figure
    from drillsmt.report import atomic_write
    fig = Figure(figsize=(10, 8), layout="constrained")
    ax = fig.subplots(3, 1, squeeze=False)[:, 0]
    for (label, (m, pset, trace, _)), ls in zip(runs.items(), ("-", "--")):
        k = {n: float(v) for n, v in pset.constants}
        ts = np.array([p.time for p in trace.points])
        pos = np.array([float(dict(p.state)["pos"]) for p in trace.points])
        w = np.array([float(dict(p.state)["w"]) for p in trace.points])
        h = k["d"] - pos - k["a2"] * k["Jr"] * w / k["c"]
        ax[0].plot(ts, pos * 1e3, ls, lw=1.2, label=label)
        ax[1].plot(ts, h * 1e6, ls, lw=1.2, label=label)
        ax[2].plot(ts, h * 1e6, ls, lw=1.2, label=label)
        d = k["d"]
    ax[0].axhline(d * 1e3, color="red", ls=":", lw=1, label="d (nerve)")
    ax[0].set_ylabel("pos [mm]")
    ax[0].set_title("depth of the drill tip", fontsize=9)
    ax[1].set_ylabel("h [µm]")
    ax[1].set_title("stopping margin h = d - pos - a2*Jr*w/c", fontsize=9)
    ax[1].set_yscale("symlog", linthresh=1.0)
    tend = max(max(p.time for p in r[2].points) for r in runs.values())
    stops = [r[2] for r in runs.values()]
    # zoom: where the checks start to reduce the inputs
    firsts = [measure(r[0], r[1], r[2])["both_inputs_on_until"] for r in runs.values()]
    lo = max(0.0, min(firsts) - 0.05)
    ax[2].set_xlim(lo, tend)
    ax[2].set_ylim(-0.5, 12)
    ax[2].set_ylabel("h [µm]")
    ax[2].set_title("zoom: the margin where the checks switch the inputs off", fontsize=9)
    for a in ax:
        a.axhline(0, color="red", lw=0.6) if a is not ax[0] else None
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=8)
    ax[-1].set_xlabel("time [s]")
    del stops
    fig.suptitle(f"model 4 vs model 5, encodings/parameters.toml, "
                 f"{runs[next(iter(runs))][2].iterations} periods of T", fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    atomic_write(path, buf.getvalue())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--periods", type=int, default=3000, help="controller periods (default 3000)")
    ap.add_argument("--plot", default=os.path.join(HERE, "docs", "drift.png"))
    ap.add_argument("--json", default=os.path.join(HERE, "benchmarks", "results",
                                                   "drift_compare.json"))
    a = ap.parse_args(argv)
    runs = {label: simulate(path, a.periods) for label, path in MODELS.items()}
    out = {}
    for label, (m, pset, trace, secs) in runs.items():
        r = measure(m, pset, trace)
        r["wall_seconds"] = round(secs, 1)
        out[label] = r
    l4, l5 = list(out)
    print(f"{a.periods} periods of T each, [drill] of encodings/parameters.toml")
    print(f"{'':26}{'both on until':>15}{'wob on':>10}{'u on':>10}{'pos after':>14}"
          f"{'closest to d':>15}{'min margin h':>15}")
    for label, r in out.items():
        print(f"{label:26}{r['both_inputs_on_until']:>13.3f} s{r['wob_on']:>8.3f} s"
              f"{r['u_on']:>8.3f} s{r['final_pos'] * 1e3:>11.6f} mm"
              f"{r['closest_to_d'] * 1e6:>12.4f} µm{r['min_margin'] * 1e6:>12.4f} µm")
    for label, r in out.items():
        print(f"{label:26} first reduction at pos = {r['pos_at_first_reduction'] * 1e3:.6f} mm, "
              f"h = {r['margin_at_first_reduction'] * 1e6:.3f} µm; inputs on {r['inputs_on']:.3f} s "
              f"in all, the last period with an input on ends at {r['last_input_off']:.3f} s")
    dpos = (out[l5]["final_pos"] - out[l4]["final_pos"]) * 1e9
    print(f"model 5 - model 4: depth {dpos:+.1f} nm after {a.periods} periods, inputs on "
          f"{out[l5]['inputs_on'] - out[l4]['inputs_on']:+.3f} s")
    os.makedirs(os.path.dirname(a.json), exist_ok=True)
    with open(a.json, "w") as fh:
        json.dump(out, fh, indent=2, sort_keys=True)
    if a.plot:
        plot(runs, a.plot)
        print(f"plot: {a.plot}")
    print(f"numbers: {a.json}")


if __name__ == "__main__":
    main()
