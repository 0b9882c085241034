"""Faults leave nothing behind: killed parents, foreign output directories, leftovers,
hostile YAML and names, unreadable files, interrupts (docs/faults.md lists them).

Each test drives the console command in a subprocess (as a user or a CI step would) or
through :func:`dzvload.cli.main`, and checks the exit code, the one line the user sees and
what is left on disk.
"""

from __future__ import annotations

import copy
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from dzvload.cli import main

pytestmark = pytest.mark.faults

ROOT = Path(__file__).resolve().parents[1]
STUDY = {
    "name": "faults",
    "aircraft": {"builtin": "nacre_bwb_surrogate"},
    "mass_cases": [{"id": 4}],
    "controllers": [
        {"type": "none", "label": "SAS only"},
        {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}, "label": "DZV"},
    ],
    "maneuver": {"type": "push_pull", "push_deg": -2.0, "pull_deg": 2.0},
    "simulation": {"duration_s": 6.0, "dt_s": 0.005},
}
SWEEP = {"parameters": [{"path": "controllers[DZV].omega", "grid": {"low": 5.0, "high": 7.0, "num": 3}}]}


def _study(tmp: Path, **changes) -> Path:
    d = copy.deepcopy(STUDY)
    d.update(changes)
    p = tmp / "study.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


def _cli(argv, capsys) -> tuple[int, str]:
    with pytest.raises(SystemExit) as info:
        main([str(a) for a in argv])
    err = capsys.readouterr().err
    return info.value.code, err


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def _console(args, **kw) -> subprocess.Popen:
    exe = [sys.executable, "-c", "from dzvload.cli import main; import sys; sys.argv[0] = 'dzvload'; main()"]
    return subprocess.Popen(exe + [str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _session_processes(sid: int) -> list[int]:
    """Live processes of a session (zombies excluded)."""
    left = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        state, session = fields[0], int(fields[3])
        if session == sid and state != "Z":
            left.append(int(d.name))
    return left


# ------------------------------------------------------------------ orphaned workers
@pytest.mark.slow(reason="a sweep must be under way in worker processes before its parent is killed")
@pytest.mark.parametrize("executor", ["pool", pytest.param("dask", marks=pytest.mark.dask)])
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the process table from /proc")
def test_workers_die_with_a_killed_parent(tmp_path, executor):
    """SIGKILL of ``dzvload sweep`` while its workers compute: within 10 s no process of its
    session is left (workers, resource tracker), so nothing holds its output open."""
    study = _study(tmp_path, sweep={"parameters": [{"path": "controllers[DZV].omega",
                                                    "grid": {"low": 4.0, "high": 8.0, "num": 40}}]})
    extra = ["-j", "2"] if executor == "pool" else ["--workers", "2"]
    proc = subprocess.Popen([sys.executable, "-m", "dzvload.cli", "sweep", study, "-o", tmp_path / "out",
                             "--chunk-points", "2", *extra], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sid = os.getsid(proc.pid)
    deadline = time.time() + 60
    while time.time() < deadline and not list((tmp_path / "out" / "results").glob("chunk-*.parquet")):
        time.sleep(0.2)
    assert len(_session_processes(sid)) >= 3, "the workers never started"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and _session_processes(sid):
        time.sleep(0.2)
    left = _session_processes(sid)
    for pid in left:  # do not leave them to the next test
        os.kill(pid, signal.SIGKILL)
    assert not left, f"processes outlived their parent: {left}"


# ------------------------------------------------------------------ output directories
def _run(study, out, capsys, *extra):
    return _cli(["run", study, "-o", out, "--quiet", "--no-plots", *extra], capsys)


def _sweep(study, out, capsys, *extra):
    sweep = study.parent / "sweep.yaml"
    sweep.write_text(yaml.safe_dump(SWEEP))
    return _cli(["sweep", study, "--sweep", sweep, "-o", out, "-j", "1", "-q", "--no-report", *extra], capsys)


def _tree(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_run_refuses_a_sweep_result_and_force_replaces_it(tmp_path, capsys):
    study = _study(tmp_path)
    out = tmp_path / "out"
    assert _sweep(study, out, capsys)[0] == 0
    before = _tree(out)
    code, err = _run(study, out, capsys)
    assert code == 2 and "is a dzvload sweep result - " in _one_error_line(err) and "(--force replaces it)" in err
    assert _tree(out) == before
    assert _run(study, out, capsys, "--force")[0] == 0
    assert (out / "manifest.json").is_file() and not (out / "sweep.json").exists()


def test_sweep_refuses_a_run_result_and_overwrite_replaces_it(tmp_path, capsys):
    study = _study(tmp_path)
    out = tmp_path / "out"
    assert _run(study, out, capsys)[0] == 0
    before = _tree(out)
    code, err = _sweep(study, out, capsys)
    assert code == 2 and "is a dzvload run result - " in _one_error_line(err) and "(--overwrite replaces it)" in err
    assert _tree(out) == before
    assert _sweep(study, out, capsys, "--overwrite")[0] == 0
    assert (out / "sweep.json").is_file() and not (out / "manifest.json").exists()


def test_a_file_dzvload_did_not_write_is_never_deleted(tmp_path, capsys):
    study = _study(tmp_path)
    out = tmp_path / "out"
    assert _run(study, out, capsys)[0] == 0
    (out / "my_notes.txt").write_text("keep me")
    code, err = _run(study, out, capsys)
    assert code == 2 and "files dzvload did not write: 'my_notes.txt'" in _one_error_line(err)
    assert (out / "my_notes.txt").read_text() == "keep me"
    sweep_out = tmp_path / "s"
    sweep_out.mkdir()
    (sweep_out / "data.csv").write_text("1,2")
    code, err = _sweep(study, sweep_out, capsys)
    assert code == 2 and "no dzvload result ('data.csv')" in _one_error_line(err)
    assert (sweep_out / "data.csv").read_text() == "1,2"


def test_leftovers_of_a_killed_run_are_recovered_or_removed(tmp_path, capsys):
    """What a SIGKILL leaves (a temporary sibling, an old copy, the target missing between
    the two renames of a file system without an atomic exchange) is mended by the next run;
    a temporary directory that a live writer holds is left alone."""
    import fcntl

    study = _study(tmp_path)
    out = tmp_path / "out"
    assert _run(study, out, capsys)[0] == 0
    good = _tree(out)
    # the target missing, its old copy beside it, plus a dead writer's half-built directory
    os.replace(out, tmp_path / ".out.old-abc123")
    dead = tmp_path / ".out.tmp-dead01"
    dead.mkdir()
    (dead / "metrics.csv").write_text("half")
    live = tmp_path / ".out.tmp-live01"
    live.mkdir()
    fd = os.open(live, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)  # a concurrent writer still building
    try:
        assert _run(study, out, capsys)[0] == 0
        names = sorted(p.name for p in tmp_path.iterdir())
        assert ".out.old-abc123" not in names and ".out.tmp-dead01" not in names
        assert ".out.tmp-live01" in names
    finally:
        os.close(fd)
    assert _tree(out).keys() == good.keys()


def test_the_swap_never_leaves_the_target_missing(tmp_path, capsys, monkeypatch):
    """While the new result replaces the old one, the target path always holds a complete
    result (an atomic exchange where the file system has one)."""
    from dzvload import outputs

    study = _study(tmp_path)
    out = tmp_path / "out"
    assert _run(study, out, capsys)[0] == 0
    seen = []
    real = outputs._exchange

    def watching(a, b):
        seen.append((b / "manifest.json").is_file())
        ok = real(a, b)
        seen.append((b / "manifest.json").is_file())
        return ok

    monkeypatch.setattr(outputs, "_exchange", watching)
    assert _run(study, out, capsys)[0] == 0
    assert seen and all(seen)


# ------------------------------------------------------------------ bounded parsing
#: nine levels of nine aliases each: 9**9 = 387 million values in about 500 bytes
BOMB = "\n".join(["x0: &x0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
                 + [f"x{i}: &x{i} [{', '.join([f'*x{i - 1}'] * 9)}]" for i in range(1, 9)]) + "\n"


@pytest.mark.parametrize("where", ["name", "description", "controllers"])
def test_an_alias_bomb_is_refused_fast_and_small(tmp_path, where):
    """A 500-byte file that expands to 387 million values: refused within 1 s of parsing and
    100 MB of memory beyond the interpreter and its imports (peak resident size, measured
    in a fresh process)."""
    text = BOMB + f"{where}: *x8\n"
    p = tmp_path / "bomb.yaml"
    p.write_text(text)
    code = ("import resource, sys, time\n"
            "from dzvload.study import load_study\n"
            "from dzvload.errors import InputError\n"
            "rss = lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024\n"
            "r0, t0 = rss(), time.perf_counter()\n"
            "try:\n    load_study(sys.argv[1])\nexcept InputError as e:\n    print(e)\n"
            "print(time.perf_counter() - t0, rss() - r0)\n")
    out = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True, timeout=60)
    msg, nums = out.stdout.strip().splitlines()
    secs, mbytes = (float(x) for x in nums.split())
    assert msg.startswith("bomb.yaml: more than 200000 values with its aliases expanded")
    assert secs < 1.0 and mbytes < 100.0, (secs, mbytes)
    assert len(text) < 600


def test_error_messages_show_a_bounded_view_of_the_value(tmp_path, capsys):
    study = _study(tmp_path, name=[list(range(50))] * 50)
    code, err = _cli(["validate", study], capsys)
    line = _one_error_line(err)
    assert code == 2 and line.startswith("error: name: [[0, 1, 2") and len(line) < 200


# ------------------------------------------------------------------ operating-system errors
def test_os_errors_are_exit_2_one_line(tmp_path, capsys):
    study = _study(tmp_path)
    code, err = _run(study, tmp_path / ("x" * 300), capsys)
    assert code == 2 and "a path whose names are at most" in _one_error_line(err)
    afile = tmp_path / "afile"
    afile.write_text("")
    for target, fragment in ((afile, "is a file - a directory"), (afile / "sub", "a path whose parents are directories")):
        code, err = _sweep(study, target, capsys)
        assert code == 2 and fragment in _one_error_line(err)
        code, err = _run(study, target, capsys)
        assert code == 2 and fragment in _one_error_line(err)
    assert not list(tmp_path.glob(".*"))


@pytest.mark.parametrize("suffix", ["npz", "mat"])
def test_a_truncated_model_file_is_exit_2(tmp_path, capsys, suffix):
    import numpy as np
    import scipy.io

    full = tmp_path / f"full.{suffix}"
    if suffix == "npz":
        np.savez(full, A=np.eye(40), B=np.ones((40, 1)))
    else:
        scipy.io.savemat(full, {"A": np.eye(40), "B": np.ones((40, 1))})
    (tmp_path / f"plant.{suffix}").write_bytes(full.read_bytes()[:100])
    study = _study(tmp_path, aircraft={"file": f"plant.{suffix}"}, mass_cases=None)
    for cmd in ("validate", "run"):
        code, err = _cli([cmd, study] + (["-o", tmp_path / "o", "--quiet"] if cmd == "run" else []), capsys)
        assert code == 2 and f"aircraft.file: plant.{suffix}" in _one_error_line(err) and "a readable" in err


# ------------------------------------------------------------------ interrupts
def _catches(pid: int, sig: int) -> bool:
    """Whether process *pid* has a handler for *sig* (the SigCgt mask of /proc/PID/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (sig - 1) & 1)
    return False


@pytest.mark.parametrize("sig, code, word", [(signal.SIGINT, 130, "interrupted (SIGINT)"),
                                            (signal.SIGTERM, 143, "terminated (SIGTERM)")])
def test_an_interrupt_says_so_and_leaves_nothing(tmp_path, sig, code, word):
    # long enough that the run is under way whenever the signal comes (minutes of work)
    study = _study(tmp_path, simulation={"duration_s": 600.0, "dt_s": 0.001})
    proc = _console(["run", study, "-o", tmp_path / "out"], cwd=tmp_path)
    deadline = time.time() + 60
    while not _catches(proc.pid, signal.SIGTERM) and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)  # until the CLI's handlers are in place
    time.sleep(0.5)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines[-1].startswith(f"{word}: nothing of an unfinished run was written"), err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study.yaml"]


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the process table from /proc")
@pytest.mark.parametrize("sig, code, word, group", [
    (signal.SIGINT, 130, "interrupted (SIGINT)", True),     # Ctrl-C: the terminal signals the whole group
    (signal.SIGTERM, 143, "terminated (SIGTERM)", False),   # a job runner signals the parent only
    pytest.param(signal.SIGKILL, -9, "", False, marks=pytest.mark.slow(reason="a second run up to its figures")),
])
def test_an_interrupt_while_figures_are_drawn(tmp_path, sig, code, word, group):
    """A signal while the figures are drawn in worker processes: the usual exit and message,
    nothing written, no worker left (SIGKILL: the workers die with their parent)."""
    study = _study(tmp_path, simulation={"duration_s": 20.0, "dt_s": 0.005}, report={"figures": "all"})
    proc = _console(["run", study, "-o", tmp_path / "out"], cwd=tmp_path, start_new_session=True)
    sid = os.getsid(proc.pid)
    deadline = time.time() + 90
    while time.time() < deadline and proc.poll() is None and not (
            list(tmp_path.glob(".out.tmp-*/figures")) and len(_session_processes(sid)) >= 2):
        time.sleep(0.02)
    time.sleep(0.3)
    assert proc.poll() is None, "the run ended before its figures were drawn"
    assert len(_session_processes(sid)) >= 2, "no worker process draws"
    (os.killpg if group else os.kill)(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    deadline = time.time() + 10
    while time.time() < deadline and _session_processes(sid):
        time.sleep(0.1)
    left = _session_processes(sid)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"processes outlived the run: {left}"
    if sig != signal.SIGKILL:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert lines[-1].startswith(f"{word}: nothing of an unfinished run was written"), err
        assert "Traceback" not in err
        assert sorted(p.name for p in tmp_path.iterdir()) == ["study.yaml"]


def test_a_signal_python_drops_is_raised_before_anything_is_written(tmp_path):
    """A signal whose exception comes while a finaliser runs (the import system runs weak
    reference callbacks) is dropped by Python; it is noted, shows no traceback, and is raised
    at the next stage or before the results are swapped in."""
    code = (
        "import sys, weakref\n"
        "from pathlib import Path\n"
        "from dzvload import cli, errors, outputs\n"
        "sys.unraisablehook = cli._unraisable\n"
        "class O: pass\n"
        "o = O(); r = weakref.ref(o, lambda _: errors.signalled(15))\n"
        "del o\n"
        "print('dropped, still running')\n"
        "try:\n"
        "    outputs.commit(Path(sys.argv[1]), lambda tmp: (tmp / 'metrics.csv').write_text('x'))\n"
        "except errors.Interrupted as exc:\n"
        "    print('raised', exc.signum)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "out")], capture_output=True, text=True,
                          timeout=60)
    assert proc.stdout.split("\n")[:2] == ["dropped, still running", "raised 15"], proc.stdout + proc.stderr
    assert proc.stderr == ""
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ names
@pytest.mark.parametrize("label, fragment", [
    ("a\x00b", "printable characters (U+0000"), (".", "other than '.' and '..'"), ("..", "other than '.' and '..'"),
    ("a\\b", "without '/' or '\\'"), ("DZV\u202e", "printable characters (U+202E"), ("tab\there", "(U+0009"),
])
def test_names_that_become_file_names_are_checked_at_validate(tmp_path, capsys, label, fragment):
    ctrls = copy.deepcopy(STUDY["controllers"])
    ctrls[1]["label"] = label
    code, err = _cli(["validate", _study(tmp_path, controllers=ctrls)], capsys)
    line = _one_error_line(err)
    assert code == 2 and line.startswith("error: controllers[1].label: ") and fragment in line
    mcs = [{"id": label}]
    code, err = _cli(["validate", _study(tmp_path, mass_cases=mcs)], capsys)
    line = _one_error_line(err)
    assert code == 2 and line.startswith("error: mass_cases[0].id: ") and fragment in line


def test_a_union_reports_the_branch_of_the_value(tmp_path, capsys):
    ctrls = copy.deepcopy(STUDY["controllers"]) + [{"type": "filter", "kind": "notch", "omega": 5.94,
                                                     "params": {"q": float("inf")}, "label": "notch"}]
    p = _study(tmp_path, controllers=ctrls)
    assert "q: .inf" in p.read_text()
    code, err = _cli(["validate", p], capsys)
    assert code == 2 and _one_error_line(err) == "error: controllers[2].params.q: inf - input should be a finite number"

