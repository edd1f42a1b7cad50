"""Sweeps: records with config/seed/version, resume after a killed sweep or a killed worker."""

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import pytest

from thomas import __version__
from thomas.errors import InputError
from thomas.experiments.records import RunRecord, read_record, write_record
from thomas.experiments.sweep import (
    SweepSpec,
    collect_results,
    get_experiment,
    make_engine,
    run_sweep,
    synthetic_curve,
)
from thomas.io.atomic import write_json_atomic

BASE = {"kind": "logistic_jump", "n_steps": 60}


def crash_once(config: dict, seed: int) -> pd.DataFrame:
    """Kills its own worker process the first time it runs a given seed, then behaves."""
    marker = Path(config["marker_dir"]) / f"crashed-{seed}"
    if seed in config["crash_seeds"] and not marker.exists():
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return synthetic_curve({k: v for k, v in config.items()
                            if k not in ("marker_dir", "crash_seeds")}, seed)


def labelled_curve(config: dict, seed: int) -> pd.DataFrame:
    """synthetic_curve with a free-form ``label`` key (text or number) left out of its config."""
    return synthetic_curve({k: v for k, v in config.items() if k != "label"}, seed)


def always_fails(config: dict, seed: int) -> pd.DataFrame:
    raise RuntimeError(f"broken experiment for seed {seed}")


def test_records_hold_config_seed_version_and_resume_skips(tmp_path):
    spec = SweepSpec.grid("synthetic_curve", base=BASE, grid={"noise": ["gaussian", "ar1"]},
                          seeds=[3, 4])
    first = run_sweep(spec, tmp_path, workers=1)
    assert first.complete and first.n_completed == 4 and not first.failures
    task = spec.tasks()[1]
    frame, metadata = read_record(task.record_path(tmp_path))
    assert metadata["config"] == task.config and metadata["seed"] == 4
    assert metadata["version"] == __version__ and metadata["experiment"] == "synthetic_curve"
    pd.testing.assert_frame_equal(frame, synthetic_curve(task.config, 4))
    results = pd.read_parquet(first.results_path)
    assert list(results.drop_duplicates(["config_index", "seed"])[["config_index", "seed"]]
                .itertuples(index=False, name=None)) == [(0, 3), (0, 4), (1, 3), (1, 4)]
    again = run_sweep(spec, tmp_path, workers=1)
    assert again.n_skipped == 4 and again.n_completed == 0
    pd.testing.assert_frame_equal(pd.read_parquet(again.results_path), results)
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep(SweepSpec("synthetic_curve", [BASE], [9]), tmp_path)


def test_killed_worker_is_retried_and_results_equal_uninterrupted(tmp_path):
    markers = tmp_path / "markers"
    markers.mkdir()
    config = {**BASE, "marker_dir": str(markers), "crash_seeds": [1, 2]}
    spec = SweepSpec(f"{__name__}:crash_once", [config], [0, 1, 2, 3])
    crashed = run_sweep(spec, tmp_path / "crashed", workers=2)
    assert sorted(p.name for p in markers.iterdir()) == ["crashed-1", "crashed-2"]
    assert crashed.complete and not crashed.failures
    clean = run_sweep(spec, tmp_path / "clean", workers=2)  # markers exist: nothing crashes now
    pd.testing.assert_frame_equal(pd.read_parquet(crashed.results_path),
                                  pd.read_parquet(clean.results_path))


def test_killed_sweep_resumes_where_it_stopped(tmp_path):
    killed, reference = tmp_path / "killed", tmp_path / "reference"
    command = [sys.executable, "-m", "thomas.cli", "sweep", "run", "synthetic_curve",
               "--out", str(killed), "--seeds", "10", "--set", "n_steps=60",
               "--set", "delay_s=0.4", "-j", "1", "--json"]
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    try:
        while len(list(killed.glob("runs/*/seed-*.parquet"))) < 3:
            assert time.monotonic() < deadline, "sweep made no progress"
            assert process.poll() is None, "sweep ended before it was killed"
            time.sleep(0.05)
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # the sweep and its worker processes
        process.wait()
    recorded = len(list(killed.glob("runs/*/seed-*.parquet")))
    assert 3 <= recorded < 10 and not (killed / "results.parquet").exists()
    leftover = next(killed.glob("runs/*")) / ".seed-9.parquet.abc.tmp"
    leftover.write_bytes(b"half a file")
    spec = SweepSpec.from_dict(json.loads((killed / "sweep.json").read_text()))
    resumed = run_sweep(spec, killed, workers=1)
    assert resumed.n_skipped == recorded and resumed.n_completed == 10 - recorded
    assert not leftover.exists()
    uninterrupted = run_sweep(spec, reference, workers=1)
    pd.testing.assert_frame_equal(pd.read_parquet(resumed.results_path),
                                  pd.read_parquet(uninterrupted.results_path))


def test_failing_experiment_is_recorded_not_fatal(tmp_path):
    spec = SweepSpec(f"{__name__}:always_fails", [BASE], [0, 1])
    result = run_sweep(spec, tmp_path, workers=1)
    assert not result.complete and result.results_path is None
    assert len(result.failures) == 2 and "broken experiment" in result.failures[0]["error"]
    error = json.loads(next(tmp_path.glob("runs/*/seed-0.error.json")).read_text())
    assert "RuntimeError" in error["error"] and error["seed"] == 0
    assert collect_results(tmp_path).empty


def test_registry_and_engine_names_are_checked():
    assert get_experiment("synthetic_curve") is synthetic_curve
    with pytest.raises(ValueError, match="synthetic_curve"):
        get_experiment("no-such-experiment")
    with pytest.raises(ValueError, match="local, ray"):
        make_engine("dask", out=".")
    with pytest.raises(ValueError, match="distinct"):
        SweepSpec("synthetic_curve", [BASE, dict(BASE)], [0])


@pytest.mark.ray
def test_ray_engine_matches_local_and_writes_only_under_the_run_folder(tmp_path):
    pytest.importorskip("ray")
    home_token = Path.home() / ".ray" / "auth_token"
    token_existed = home_token.exists()
    tmp_ray_existed = Path("/tmp/ray").exists()
    spec = SweepSpec("synthetic_curve", [BASE], [0, 1, 2])
    with pytest.raises(ValueError, match="socket"):
        run_sweep(spec, tmp_path / ("long" * 20), engine="ray", workers=1)
    short = Path(tempfile.mkdtemp(prefix="thr", dir="/tmp"))  # Unix sockets: paths < 108 bytes
    out = short / "r"
    environment = os.environ.get("RAY_AUTH_TOKEN_PATH")
    ray_result = run_sweep(spec, out, engine="ray", workers=1)
    assert os.environ.get("RAY_AUTH_TOKEN_PATH") == environment
    local = run_sweep(spec, tmp_path / "l", workers=1)
    pd.testing.assert_frame_equal(pd.read_parquet(ray_result.results_path),
                                  pd.read_parquet(local.results_path))
    assert (out / ".ray").is_dir() and any((out / ".ray").glob("session_*"))
    assert home_token.exists() == token_existed
    assert Path("/tmp/ray").exists() == tmp_ray_existed
    shutil.rmtree(short)


def test_cli_spec_file_and_bad_options(tmp_path):
    from typer.testing import CliRunner

    from thomas.cli import app

    spec = {"experiment": "synthetic_curve", "base": BASE, "grid": {"noise": ["gaussian"]},
            "seeds": [0, 1]}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    runner = CliRunner()
    done = runner.invoke(app, ["sweep", "run", "--spec", str(tmp_path / "spec.json"),
                               "--out", str(tmp_path / "s"), "-j", "1", "--json"])
    assert done.exit_code == 0, done.output
    assert json.loads(done.stdout)["n_completed"] == 2
    bad = runner.invoke(app, ["sweep", "run", "synthetic_curve", "--out", str(tmp_path / "b"),
                              "--set", "n_steps"])
    assert bad.exit_code == 2 and "KEY=VALUE" in bad.output
    unknown = runner.invoke(app, ["sweep", "run", "synthetic_curve", "--out", str(tmp_path / "u"),
                                  "--engine", "dask"])
    assert unknown.exit_code == 2 and "local, ray" in unknown.output


def test_cli_collect_partial(tmp_path):
    from typer.testing import CliRunner

    from thomas.cli import app

    run_sweep(SweepSpec("synthetic_curve", [BASE], [0, 1]), tmp_path / "s", workers=1)
    result = CliRunner().invoke(app, ["sweep", "collect", str(tmp_path / "s")])
    assert result.exit_code == 0 and "2 runs" in result.output
    assert len(pd.read_parquet(tmp_path / "s" / "partial.parquet")) == 2 * BASE["n_steps"]
    assert CliRunner().invoke(app, ["sweep", "collect", str(tmp_path)]).exit_code == 2


# -- sweeps are safe to share (issue 13 item 3) ------------------------------------------------


def _start_cli_sweep(out: Path, *extra: str) -> subprocess.Popen:
    command = [sys.executable, "-m", "thomas.cli", "sweep", "run", "synthetic_curve",
               "--out", str(out), "--seeds", "6", "--set", "n_steps=40", "--set", "delay_s=0.5",
               "-j", "1", "--json", *extra]
    return subprocess.Popen(command, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_for(condition, process, what: str, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        assert process.poll() is None, f"sweep ended before {what}"
        time.sleep(0.05)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}").exists() and "Z" not in Path(f"/proc/{pid}/stat").read_text().split()[2]


def _children(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def test_a_busy_folder_is_refused_before_anything_in_it_is_touched(tmp_path):
    from thomas.io.lock import FolderLock, FolderLockedError

    spec = SweepSpec("synthetic_curve", [BASE], [0])
    partial = tmp_path / "runs" / "abc" / ".seed-0.parquet.x.tmp"  # another sweep's write in flight
    partial.parent.mkdir(parents=True)
    partial.write_bytes(b"half")
    with FolderLock(tmp_path):  # another open file: flock conflicts as with another process
        with pytest.raises(FolderLockedError, match=f"in use by process {os.getpid()}"):
            run_sweep(spec, tmp_path, workers=1)
        with pytest.raises(FolderLockedError, match="in use"):
            FolderLock(tmp_path, wait=True, timeout_s=0.3).acquire()
    assert partial.exists() and not (tmp_path / "sweep.json").exists()


def test_lock_of_a_killed_process_is_taken_over(tmp_path):
    from thomas.io.lock import FolderLock

    holder = subprocess.run(
        [sys.executable, "-c", "import os, signal, sys\n"
         "from thomas.io.lock import FolderLock\n"
         "FolderLock(sys.argv[1]).acquire()\n"
         "print(os.getpid(), flush=True)\n"
         "os.kill(os.getpid(), signal.SIGKILL)\n", str(tmp_path)],
        capture_output=True, text=True, timeout=60)
    assert holder.returncode == -signal.SIGKILL
    with FolderLock(tmp_path) as lock:
        assert lock.previous_holder["pid"] == int(holder.stdout)
    with FolderLock(tmp_path) as lock:  # a clean release leaves no note behind
        assert lock.previous_holder is None


@pytest.mark.slow
def test_second_cli_sweep_into_a_busy_folder_refuses_and_first_one_is_unharmed(tmp_path):
    out = tmp_path / "shared"
    first = _start_cli_sweep(out)
    try:
        _wait_for(lambda: any(out.glob("runs/*/seed-*.parquet")), first, "a first record")
        second = _start_cli_sweep(out)
        _, errors = second.communicate(timeout=120)
        assert second.returncode == 2 and f"in use by process {first.pid}" in errors
        stdout, _ = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
            first.wait()
    assert first.returncode == 0
    summary = json.loads(stdout)
    assert summary["n_completed"] == 6 and summary["results"]
    waited = _start_cli_sweep(out, "--wait")
    stdout, _ = waited.communicate(timeout=120)
    assert json.loads(stdout)["n_skipped"] == 6


@pytest.mark.slow
def test_sigkilled_sweep_takes_its_workers_along_and_its_lock_is_taken_over(tmp_path):
    out = tmp_path / "killed"
    process = _start_cli_sweep(out)
    try:
        _wait_for(lambda: any(out.glob("runs/*/seed-*.parquet")), process, "a first record")
        workers = [pid for pid in _children(process.pid)
                   if b"multiprocessing" in Path(f"/proc/{pid}/cmdline").read_bytes()]
        assert workers, "no pool worker found"
    finally:
        os.kill(process.pid, signal.SIGKILL)  # only the main process, not its group
        process.wait()
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers):
        assert time.monotonic() < deadline, "pool workers outlived the killed sweep by 10 s"
        time.sleep(0.1)
    spec = SweepSpec.read(out / "sweep.json")
    resumed = run_sweep(spec, out, workers=1)
    assert resumed.took_over is not None and resumed.took_over["pid"] == process.pid
    assert resumed.complete and resumed.n_skipped >= 1


@pytest.mark.parametrize("damage", [
    b"",
    pytest.param(b"PAR1 half a record", marks=pytest.mark.slow),
    pytest.param("seed 0's record", marks=pytest.mark.slow),
])
def test_damaged_record_is_run_again_and_collect_reports_it(tmp_path, damage):
    from typer.testing import CliRunner

    from thomas.cli import app

    spec = SweepSpec("synthetic_curve", [BASE], [0, 1, 2])
    write_json_atomic(spec.as_dict(), tmp_path / "sweep.json")  # the layout of sweep.py's docstring
    for task in spec.tasks():  # what a sweep that finished every run has recorded
        write_record(synthetic_curve(task.config, task.seed),
                     RunRecord("synthetic_curve", task.config, task.seed), task.record_path(tmp_path))
    first, broken = spec.tasks()[0].record_path(tmp_path), spec.tasks()[1].record_path(tmp_path)
    if isinstance(damage, bytes):
        broken.write_bytes(damage)
        collected = CliRunner().invoke(app, ["sweep", "collect", str(tmp_path)])
        assert collected.exit_code == 0, collected.output
        flat = " ".join(collected.output.split())
        assert "2 runs" in flat and f"skipped: {broken}" in flat
    else:
        shutil.copyfile(first, broken)  # a readable record, but of another run
    resumed = run_sweep(spec, tmp_path, workers=1)
    assert resumed.rerun == [str(broken)] and resumed.n_completed == 1 and resumed.complete
    frame, metadata = read_record(broken)
    assert metadata["seed"] == 1
    pd.testing.assert_frame_equal(frame, synthetic_curve(BASE, 1))


@pytest.mark.parametrize("options, words", [
    (["--engine", "foo"], "unknown engine 'foo'"),
    (["--workers", "0"], "--workers"),
    (["--max-attempts", "0"], "--max-attempts"),
    (["--seeds", "0"], "--seeds"),
    (["--seed-list", "1,x"], "comma-separated integers"),
    (["--seed-list", "-1"], "must be a seed (an integer in [0, 9223372036854775807]), got -1"),
    (["--seed-list", "1,1"], "distinct"),
    (["--address", "x:1"], "--engine ray"),
    (["--seeds", "1000000000"], "--seeds: must be an integer in [1, 1000000], got 1000000000"),
    ([f"--grid=k{i}=" + ",".join(map(str, range(10))) for i in range(7)], "at most 1000000"),
])
def test_bad_sweep_options_leave_nothing_behind(tmp_path, options, words):
    from typer.testing import CliRunner

    from thomas.cli import app

    out = tmp_path / "never"
    result = CliRunner().invoke(app, ["sweep", "run", "synthetic_curve", "--out", str(out),
                                      *options])
    assert result.exit_code == 2, result.output
    assert words in " ".join(result.output.split()) and "Traceback" not in result.output
    assert not out.exists()


@pytest.mark.parametrize("text, words", [
    ("", "not JSON"),
    ("{", "line 1"),
    ("[1, 2]", "JSON object"),
    ('{"experiment": "synthetic_curve", "seeds": "abc"}', "list of integers"),
    ('{"experiment": "synthetic_curve", "seeds": [1.5]}', "must be a seed (an integer in [0, 9223372036854775807]), got 1.5"),
    ('{"experiment": "synthetic_curve", "configs": [1]}', "must be an object"),
    ('{"experiment": "synthetic_curve", "grid": {"noise": "ar1"}}', "non-empty list"),
    ('{"experiment": "synthetic_curve", "sedes": [0]}', "unknown key"),
    ('{"seeds": [0]}', "missing key 'experiment'"),
    ('{"experiment": 3}', "experiment name"),
])
def test_bad_spec_files_name_the_file_and_leave_nothing_behind(tmp_path, text, words):
    from typer.testing import CliRunner

    from thomas.cli import app

    spec = tmp_path / "spec[1].json"
    spec.write_text(text)
    out = tmp_path / "never"
    result = CliRunner().invoke(app, ["sweep", "run", "--spec", str(spec), "--out", str(out)])
    assert result.exit_code == 2, result.output
    flat = " ".join(result.output.split())
    assert words in flat and str(spec) in flat and "Traceback" not in result.output
    assert not out.exists()


def test_collect_on_a_damaged_sweep_json_is_exit_2(tmp_path):
    from typer.testing import CliRunner

    from thomas.cli import app

    (tmp_path / "sweep.json").write_bytes(b"\xff\xfe")
    result = CliRunner().invoke(app, ["sweep", "collect", str(tmp_path)])
    assert result.exit_code == 2 and "not UTF-8" in result.output


def _processes_using(folder: Path) -> list[int]:
    """Processes (not zombies) with a file open under ``folder`` or naming it in their command."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if entry.joinpath("stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
                continue
            links = [os.readlink(fd) for fd in entry.joinpath("fd").iterdir()]
            command = entry.joinpath("cmdline").read_bytes()
        except OSError:
            continue
        if any(link.startswith(str(folder)) for link in links) or str(folder).encode() in command:
            found.append(int(entry.name))
    return found


@pytest.mark.slow
@pytest.mark.ray
def test_sigkilled_ray_sweep_leaves_no_ray_processes_behind():
    pytest.importorskip("ray")
    short = Path(tempfile.mkdtemp(prefix="thk", dir="/tmp"))  # Unix sockets: paths < 108 bytes
    out = short / "o"
    process = _start_cli_sweep(out, "--engine", "ray")
    try:
        _wait_for(lambda: any(out.glob("runs/*/seed-*.parquet")), process, "a first record")
        assert len(_processes_using(out / ".ray")) >= 3  # raylet, GCS, agents, workers
    finally:
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
    deadline = time.monotonic() + 5 + 10  # the reaper's poll, then its grace period
    while _processes_using(out):
        assert time.monotonic() < deadline, f"left running: {_processes_using(out)}"
        time.sleep(0.2)
    shutil.rmtree(short)


def test_configs_mixing_text_and_numbers_in_one_key_collect_to_text(tmp_path):
    # an experiment free to take 0 and "0.0" in one key; the column must still be one type
    spec = SweepSpec(f"{__name__}:labelled_curve",
                     [{"label": 0, "n_steps": 20}, {"label": "0.0", "n_steps": 20}], [0])
    run_sweep(spec, tmp_path / "sw", workers=1)
    table = collect_results(tmp_path / "sw")
    assert sorted(set(table["config.label"])) == ["0", "0.0"]
    table.to_parquet(tmp_path / "again.parquet")  # what `sweep run` writes as results.parquet


def test_a_config_the_experiment_cannot_run_is_refused_before_any_work(tmp_path):
    spec = SweepSpec("synthetic_curve", [{"kind": "logistic_jump"}, {"kind": "nonsense"}], [0, 1])
    with pytest.raises(InputError, match=r"--set/--grid kind: must be one of .*logistic_jump.*, got 'nonsense' "
                                          r"\(config \{\"kind\": \"nonsense\"\}\)"):
        run_sweep(spec, tmp_path / "sw", workers=1)
    assert not (tmp_path / "sw").exists()


@pytest.mark.slow
def test_sigterm_before_any_record_stops_the_workers_and_leaves_nothing_behind(tmp_path):
    out = tmp_path / "terminated"
    process = _start_cli_sweep(out, "--set", "delay_s=60")  # the last --set wins
    _wait_for(lambda: (out / "sweep.json").exists(), process, "the sweep folder")
    time.sleep(1.0)  # the worker is inside its 60-s run
    started = time.monotonic()
    os.kill(process.pid, signal.SIGTERM)
    process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGTERM
    assert time.monotonic() - started < 30  # the run in flight was not waited for
    assert not out.exists()


def test_the_reaper_finds_the_holders_of_the_dead_sweeps_session_only(tmp_path):
    """The reaper (a plain script) kills processes with a file open in the Ray session of the
    sweep that died (session_<date>_<its pid>), not those of a newer sweep's session."""
    import subprocess
    import sys

    from thomas.experiments.sweep import reaper

    folder = tmp_path / ".ray"
    dead, newer = folder / "session_2026_4242", folder / "session_2026_5151"
    for session in (dead, newer):
        session.mkdir(parents=True)
        (session / "log").write_text("")
    holding = "import sys, time; f = open(sys.argv[1]); print('open', flush=True); time.sleep(60)"
    processes = [subprocess.Popen([sys.executable, "-c", holding, str(s / "log")], stdout=subprocess.PIPE,
                                  text=True) for s in (dead, newer)]
    try:
        for process in processes:
            assert process.stdout.readline().strip() == "open"
        found = set(reaper.holders(str(folder), 4242))
        assert processes[0].pid in found and processes[1].pid not in found
    finally:
        for process in processes:
            process.kill()
            process.wait()


def test_the_reaper_starts_as_a_script_without_importing_thomas(tmp_path):
    import subprocess
    import sys

    from thomas.experiments.sweep import reaper

    code = subprocess.run([sys.executable, "-I", "-X", "importtime", reaper.__file__, "1", str(tmp_path),
                           "0.01", "0"], capture_output=True, text=True, timeout=30)
    assert code.returncode == 0, code.stderr  # parent pid 1 is not ours: it reaps at once and stops
    assert "thomas" not in code.stderr and "numpy" not in code.stderr
