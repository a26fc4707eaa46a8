"""``python -m drillsmt`` leaves without the interpreter's teardown
(``drillsmt/__main__.py``): the command's output must still arrive whole,
its exit code must be the command's, and a tool that runs the module
through ``runpy`` (a profiler) must get control back."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
ARCHIVE = 'ArchiveEntry "a"\nProblem 1 > 0 End.\nEnd.\n'


def test_output_and_exit_codes_survive_the_fast_exit(tmp_path):
    good, bad = tmp_path / "a.kyx", tmp_path / "b.kyx"
    good.write_text(ARCHIVE * 400)            # more than a pipe's buffer
    bad.write_text('ArchiveEntry "b"\nProblem 1 > End.\nEnd.\n')
    script = ("import subprocess, sys\n"
              "for f in sys.argv[1:]:\n"
              "    p = subprocess.run([sys.executable, '-m', 'drillsmt', 'upgrade', f],\n"
              "                       capture_output=True, text=True)\n"
              "    print(p.returncode, len(p.stdout), p.stdout.count('End.'), 'b.kyx:2:' in p.stderr)\n")
    p = subprocess.run([sys.executable, "-c", script, str(good), str(bad)], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    ok, err = p.stdout.splitlines()
    code, _, ends, _ = ok.split(" ", 3)
    assert code == "0" and int(ends) == 800, ok
    code, size, _, located = err.split(" ", 3)
    assert code == "2" and size == "0" and located == "True", err


def test_a_tool_running_the_module_through_runpy_gets_control_back(tmp_path):
    f = tmp_path / "a.kyx"
    f.write_text(ARCHIVE)
    code = ("import runpy, sys\n"
            f"sys.argv = ['drillsmt', 'upgrade', {str(f)!r}]\n"
            "try:\n"
            "    runpy.run_module('drillsmt', run_name='__main__')\n"
            "except SystemExit as e:\n"
            "    print('back with', e.code)\n")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert p.stdout.splitlines()[-1] == "back with 0", p.stdout + p.stderr


def test_the_installed_script_is_the_program_too(tmp_path):
    assert 'drillsmt = "drillsmt.__main__:run"' in (ROOT / "pyproject.toml").read_text()
    f = tmp_path / "a.kyx"
    f.write_text(ARCHIVE * 400)
    code = ("import sys\n"
            f"sys.argv = ['drillsmt', 'upgrade', {str(f)!r}]\n"
            "from drillsmt.__main__ import run\n"
            "run()\n"
            "print('not left')\n")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.count("End.") == 800, p.stderr
    assert "not left" not in p.stdout
