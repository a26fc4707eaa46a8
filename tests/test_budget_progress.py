"""--max-seconds on every long command (a wall-clock bound on the whole
command: what is not decided is unknown, reason budget, exit 3) and
progress bars (on a terminal only: never in pipes or JSON)."""

from __future__ import annotations

import fcntl
import json
import os
import pty
import struct
import subprocess
import sys
import termios
import threading
import time

import pytest

from conftest import ENCODINGS, ROOT
from drillsmt import progress

MODEL1 = str(ENCODINGS / "1-basic-motion.kyx")


def run(*args, timeout=300, env=None):
    e = dict(os.environ, PYTHONPATH=str(ROOT), DRILLSMT_NO_PROGRESS="1") if env is None else env
    p = subprocess.run([sys.executable, "-m", "drillsmt", *args], cwd=ROOT,
                       capture_output=True, text=True, timeout=timeout, env=e)
    return p.returncode, p.stdout, p.stderr


def test_bmc_prints_each_depth_as_it_completes_and_stops_at_the_budget():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.monotonic()
    p = subprocess.Popen([sys.executable, "-m", "drillsmt", "bmc", MODEL1, "--depth", "100000",
                          "--timeout", "1", "--max-seconds", "4"], cwd=ROOT, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = p.stdout.readline()
    second = p.stdout.readline()
    seen = time.monotonic() - t0
    rest, err = p.communicate(timeout=120)
    wall = time.monotonic() - t0
    assert p.returncode == 3, rest + err
    assert first.startswith("== ") and second.startswith("   depth 0: unsat")
    # the first depth came out while the search went on
    assert seen < wall - 1, (seen, wall)
    assert "bmc: unknown (reason: budget, --max-seconds 4 spent)" in rest
    assert "Traceback" not in err
    # a bound on the whole command, with room for the machine's load
    assert wall < 4 + 30, wall


def test_bmc_json_is_unchanged_by_the_streamed_lines():
    code, out, _ = run("bmc", MODEL1, "--depth", "1", "--json")
    assert code == 0
    doc = json.loads(out)
    assert [row["depth"] for row in doc["results"][0]["per_depth"]] == [0, 1]


def test_mutate_budget_leaves_mutants_unknown_and_exits_3():
    from drillsmt.commands import mutate
    import io
    out, err = io.StringIO(), io.StringIO()
    code = mutate.run_file(MODEL1, 10.0, out=out, err=err, max_seconds=0.001)
    assert code == 3, out.getvalue() + err.getvalue()
    assert "--max-seconds spent" in err.getvalue()


def test_fuzz_budget_lists_what_was_not_fuzzed():
    code, out, err = run("fuzz", "all", "--examples", "5", "--batch", "10", "--max-seconds",
                         "0.001", "--json")
    assert code == 3, out + err
    doc = json.loads(out)
    assert doc["results"] == [] and len(doc["not_fuzzed"]) >= 5   # every entry of all
    assert all(e["verdict"] == "unknown" and e["reason"] == "budget" for e in doc["not_fuzzed"])
    assert "reason: budget" in err


def test_bench_budget_says_what_was_not_timed(tmp_path):
    code, out, err = run("bench", "--max-seconds", "0.001", "--no-plot", "--no-floor",
                         "--out", str(tmp_path))
    assert code == 3, out + err
    assert "not timed (reason: budget)" in err and "1-basic-motion.kyx" in err


def test_every_long_command_takes_max_seconds():
    for name in ("check", "bmc", "fuzz", "mutate", "bench"):
        code, out, _ = run(name, "--help")
        assert code == 0 and "--max-seconds" in out, name


# --------------------------------------------------------------- progress
class _Tty:
    def isatty(self):
        return True


def test_progress_is_shown_on_a_terminal_only():
    assert progress.shown(False, _Tty()) and not progress.shown(True, _Tty())
    assert not progress.shown(False, open(os.devnull, "w"))
    os.environ["DRILLSMT_NO_PROGRESS"] = "1"
    try:
        assert not progress.shown(False, _Tty())
    finally:
        del os.environ["DRILLSMT_NO_PROGRESS"]


def test_no_bar_and_no_tqdm_in_a_pipe():
    code = ("import sys; from drillsmt import cli; c = cli.main(['check', %r]); "
            "print('tqdm' in sys.modules, c)" % MODEL1)
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    assert p.stdout.strip().splitlines()[-1] == "False 0", p.stdout + p.stderr
    assert p.stderr == ""


def test_a_bar_on_a_terminal_stderr_and_clean_stdout():
    master, slave = pty.openpty()
    # a terminal 100 columns wide (a fresh pty has none: tqdm would draw nothing)
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("DRILLSMT_NO_PROGRESS", None)
    p = subprocess.Popen([sys.executable, "-m", "drillsmt", "check", MODEL1,
                          str(ENCODINGS / "2-angular-motion.kyx")], cwd=ROOT, env=env,
                         stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    got = []

    def read():          # the terminal's side, while the command runs
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                return
            if not chunk:
                return
            got.append(chunk)
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    out, _ = p.communicate(timeout=120)
    reader.join(timeout=10)
    bar = b"".join(got)
    os.close(master)
    assert p.returncode == 0
    assert b"check" in bar and b"\r" in bar            # tqdm drew on the terminal
    assert b"\r" not in out and b"\x1b" not in out     # the piped stdout stays clean
    assert out.decode().splitlines()[-1].startswith("total: 2 entries: 2 proved")


@pytest.mark.slow
def test_a_fuzz_campaign_ends_at_the_deadline_and_counts_its_runs():
    from drillsmt.commands.common import models
    from drillsmt.dynamics import fuzz
    [model] = models(MODEL1)
    seen = []
    t0 = time.monotonic()
    r = fuzz.fuzz_campaign(model, 100_000, 0, 2, MODEL1, 4000, deadline=t0 + 1.0,
                           on_example=lambda: seen.append(1))
    wall = time.monotonic() - t0
    assert r.violation is None and 0 < r.examples < 100_000
    assert len(seen) >= r.examples            # the bar saw every run
    assert r.phases != ("hypothesis", "batch")  # the batch phase was skipped
    assert wall < 1.0 + 20, wall
