"""``travlib simulate``: options, one-line JSON, errors, and resuming after a real SIGKILL."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import travlib.cli as cli
from travlib.sim.cli import spec_from_args
from travlib.sim.dataset import load_dataset

REPO = Path(__file__).resolve().parents[1]
JSON_KEYS = {"runs", "excluded_runs", "samples", "traversable_fraction", "simulated_seconds", "wall_seconds",
             "non_traversable_fraction", "stop_sites", "excluded_by_reason"}
COMPARED = ("trajectories.parquet", "runs.parquet", "samples.parquet", "patches.npy")

#: Runs the command line in a fresh interpreter, with ``simulate`` registered.
RUNNER = ("import sys, travlib.cli as c\n"
          "if 'travlib.sim.cli' not in c.COMMAND_MODULES: c.COMMAND_MODULES.append('travlib.sim.cli')\n"
          "sys.exit(c.main(sys.argv[1:]))")


@pytest.fixture(autouse=True)
def _simulate_registered(monkeypatch):
    if "travlib.sim.cli" not in cli.COMMAND_MODULES:
        monkeypatch.setattr(cli, "COMMAND_MODULES", [*cli.COMMAND_MODULES, "travlib.sim.cli"])


@pytest.fixture(scope="module")
def step_file(tmp_path_factory):
    """A 3 m x 3 m map (0.02 m/px) with a 0.2 m step up at x = 1.5 m."""
    x = (np.arange(150) + 0.5) * 0.02
    z = np.zeros((150, 150))
    z[:, x > 1.5] = 0.2
    path = tmp_path_factory.mktemp("maps") / "step.npy"
    np.save(path, z)
    return path


def args_for(step_file, out, *extra) -> list[str]:
    return ["simulate", "--set", str(step_file), "--resolution", "0.02", "--seed", "2", "--out", str(out),
            *extra]


def parse(argv) -> argparse.Namespace:
    return cli.build_parser().parse_args(argv)


def test_json_is_one_line_with_the_contract_keys(step_file, tmp_path, capfd):
    rc = cli.main(args_for(step_file, tmp_path / "d", "--runs", "3", "--max-duration", "3", "--workers", "1",
                           "--json"))
    out, err = capfd.readouterr()
    assert rc == 0
    lines = out.strip().splitlines()
    assert len(lines) == 1
    info = json.loads(lines[0])
    assert JSON_KEYS <= set(info)
    assert info["runs"] == 3 and info["excluded_runs"] == 0 and info["samples"] > 0
    assert 0 <= info["traversable_fraction"] <= 1 and info["simulated_seconds"] > 0
    assert info["non_traversable_fraction"] == pytest.approx(1 - info["traversable_fraction"])
    assert info["stop_sites"] == load_dataset(tmp_path / "d").meta["counts"]["stop_sites"] >= 0
    assert info["label_kind"] == "traversable" and Path(info["out"]) == tmp_path / "d"
    ds = load_dataset(tmp_path / "d")
    assert len(ds) == info["samples"] and (tmp_path / "d" / "recording.rrd").stat().st_size > 0
    assert "simulate" not in err  # no progress bar with --json


def test_human_output_and_turn_runs(step_file, tmp_path, capfd):
    rc = cli.main(args_for(step_file, tmp_path / "t", "--runs", "2", "--turn", "--workers", "1",
                           "--no-recording"))
    out, _ = capfd.readouterr()
    assert rc == 0 and "samples from 2 runs" in out and "turnable" in out
    assert not (tmp_path / "t" / "recording.rrd").exists()
    assert load_dataset(tmp_path / "t").meta["mode"] == "turn"


def test_spec_from_args():
    s = spec_from_args(parse(["simulate", "--set", "training", "--terrains", "2", "--runs", "5",
                              "--out", "x"]))
    assert (s.source, s.n_terrains, s.n_runs, s.target_samples) == ("training", 2, 5, None)
    assert s.mode == "straight"
    s = spec_from_args(parse(["simulate", "--set", "quarry", "--turn", "--seed", "9", "--out", "x"]))
    assert (s.mode, s.seed, s.n_runs, s.name) == ("turn", 9, 8, "quarry_turn")  # smoke profile: 8 turn runs
    s = spec_from_args(parse(["simulate", "--set", "gravelpit", "--samples", "50", "--max-duration", "5",
                              "--out", "x"]))
    assert s.sources == ("gravelpit1", "gravelpit5") and s.target_samples == 50 and s.run.max_duration_s == 5
    s = spec_from_args(parse(["simulate", "--set", "gravelpit1", "--out", "x"]))
    assert s.source == "gravelpit1" and s.target_samples == 300  # smoke real_samples


@pytest.mark.parametrize("extra, message", [
    (["--set", "nowhere.png", "--runs", "1"], "no such file"),
    (["--set", "quarry", "--runs", "1", "--resolution", "0.02"], "known scale"),
    (["--set", "quarry", "--runs", "1", "--terrains", "2"], "--terrains"),
    (["--set", "training", "--runs", "1", "--workers", "0"], "--workers"),
])
def test_user_errors_are_one_line_with_status_2(tmp_path, capsys, extra, message):
    rc = cli.main(["simulate", "--out", str(tmp_path / "o"), *extra])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_out_that_cannot_be_written_is_one_line_with_status_2(step_file, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    for out in (blocker, blocker / "below"):
        rc = cli.main(args_for(step_file, out, "--runs", "1", "--workers", "1"))
        err = capsys.readouterr().err
        assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
        assert str(blocker) in err


def test_scheduler_that_does_not_answer_is_one_line_with_status_2(step_file, tmp_path, capsys):
    import socket

    with socket.socket() as s:                              # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.monotonic()
    rc = cli.main(args_for(step_file, tmp_path / "o", "--runs", "1", "--scheduler", f"tcp://127.0.0.1:{port}"))
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "scheduler" in err and time.monotonic() - start < 60


def test_workers_exit_soon_after_the_command_is_killed(step_file, tmp_path):
    """kill -9 of the command alone (not its process group): its worker processes follow within seconds."""
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = tmp_path / "k"
    argv = args_for(step_file, out, "--runs", "40", "--workers", "2", "--json")
    proc = subprocess.Popen([sys.executable, "-c", RUNNER, *argv], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        children: list[int] = []
        while len(children) < 2 or not (out / "runs").is_dir():   # the workers are busy
            assert proc.poll() is None and time.monotonic() < deadline
            kids = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text()
            children = [int(c) for c in kids.split()]
            time.sleep(0.05)
        workers = [c for c in children if "spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes().decode()]
        assert len(workers) == 2
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 5.0
        alive = workers
        while alive and time.monotonic() < deadline:
            time.sleep(0.1)
            alive = [w for w in workers if Path(f"/proc/{w}").exists()
                     and "Z" not in Path(f"/proc/{w}/stat").read_text().split()[2]]
        assert not alive, f"workers {alive} still running 5 s after the command was killed"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)


def test_png_without_scale_and_both_sizes_are_refused(tmp_path, capsys):
    from PIL import Image

    Image.fromarray(np.zeros((80, 80), dtype=np.uint8)).save(tmp_path / "m.png")
    rc = cli.main(["simulate", "--set", str(tmp_path / "m.png"), "--runs", "1", "--out", str(tmp_path / "o")])
    assert rc == 2 and "--resolution" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        parse(["simulate", "--set", "training", "--runs", "1", "--samples", "5", "--out", "o"])
    assert exc.value.code == 2


def test_killed_generation_resumes_to_the_same_dataset(step_file, tmp_path, capfd):
    """Start the command, SIGKILL it (and its workers) once some chunks are written, start it again."""
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    killed = tmp_path / "killed"
    argv = args_for(step_file, killed, "--runs", "16", "--max-duration", "6", "--workers", "2", "--json")
    proc = subprocess.Popen([sys.executable, "-c", RUNNER, *argv], env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while len(list((killed / "runs").glob("runs-*.parquet"))) < 2:
            assert proc.poll() is None, "the command ended before it could be killed"
            assert time.monotonic() < deadline, "no chunk file appeared"
            time.sleep(0.02)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)  # the command and its worker processes
        proc.communicate()
    assert not (killed / "meta.json").exists(), "it finished before the kill"
    before = {p.name: p.read_bytes() for p in (killed / "runs").glob("runs-*.parquet")}
    assert 2 <= len(before)

    again = subprocess.run([sys.executable, "-c", RUNNER, *argv], env=env, capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stderr
    (line,) = again.stdout.strip().splitlines()  # pybullet's own prints do not reach stdout
    assert json.loads(line)["runs"] == 16
    after = {p.name: p.read_bytes() for p in (killed / "runs").glob("runs-*.parquet")}
    assert all(after.get(name) == data for name, data in before.items())  # kept as written
    ds = load_dataset(killed)
    runs = ds.runs()
    assert runs["run_id"].tolist() == list(range(16))
    assert ds.trajectories().groupby("run_id").size().tolist() == runs["n_poses"].tolist()  # no duplicates

    ref = tmp_path / "ref"
    assert cli.main(args_for(step_file, ref, "--runs", "16", "--max-duration", "6", "--workers", "1",
                             "--json")) == 0
    capfd.readouterr()
    for f in COMPARED:
        assert (killed / f).read_bytes() == (ref / f).read_bytes(), f
