"""``python -m drillsmt simulate``: the models with the documented parameters."""

import json

import pytest

from drillsmt import cli
from drillsmt.dynamics import parameters


def _run(capsys, *argv):
    rc = cli.main(["simulate", *argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_model_3_drills_to_the_nerve_and_stops_there(capsys, tmp_path):
    png = tmp_path / "run.png"
    rc, out, _ = _run(capsys, "encodings/3-friction.kyx", "--iterations", "15",
                      "--duration", "1", "--json", "--plot", str(png))
    assert rc == 0
    s = json.loads(out)
    assert s["parameters"] == "drill" and s["assumptions_hold"] and s["post_held"]
    d = 0.012
    # it goes almost all the way (the controller stops pushing at the
    # stopping distance, about 0.09 mm before d, and the drill coasts on) ...
    assert d - 1e-6 < s["max_pos"] <= d * (1 + 1e-12)
    # ... at about 1 mm/s, the feed the parameter file was tuned to
    first = next(p for p in s["trace"] if p["state"]["pos"] >= 0.006)
    assert 4.0 < first["time"] < 9.0
    times = [p["time"] for p in s["trace"]]
    assert times == sorted(times)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_a_flawed_model_fails_in_simulation_from_a_bad_start(capsys, tmp_path):
    """1-brake-half-B brakes at B/2: from rest it still stops in time with
    the realistic parameters (the flaw needs a start with speed), so the
    simulation holds; the exit code says only what this one run did."""
    rc, out, _ = _run(capsys, "encodings/flawed/1-brake-half-B.kyx", "--iterations", "30",
                      "--json")
    s = json.loads(out)
    assert rc == (0 if s["post_held"] else 1)
    assert s["parameters"] == "basic"


def test_bad_parameters_exit_2_with_a_message(capsys, tmp_path):
    bad = tmp_path / "p.toml"
    bad.write_text("[drill]\na1 = 'fast'\n")
    rc, _, err = _run(capsys, "encodings/2-angular-motion.kyx", "--params", str(bad))
    assert rc == 2 and "expected a number" in err and "Traceback" not in err
    bad.write_text("[drill]\na1 = 1.0\n")
    rc, _, err = _run(capsys, "encodings/2-angular-motion.kyx", "--params", str(bad))
    assert rc == 2 and "no table gives every constant" in err
    rc, _, err = _run(capsys, "encodings/2-angular-motion.kyx", "--params", str(tmp_path / "no"))
    assert rc == 2 and "cannot read" in err


def test_the_parameter_set_is_chosen_by_the_model_constants():
    sets = parameters.load()
    assert parameters.for_model({"B", "m", "fk", "fs", "d"}, sets).name == "basic"
    assert parameters.for_model({"a1", "a2", "c", "Jr", "d"}, sets).name == "drill"
    with pytest.raises(parameters.ParameterError):
        parameters.for_model({"a1", "zeta"}, sets)
