"""``gafd-cad batch``: every part in its own process; a hanging, a crashing and a bad part beside good
ones are rows that say why; --resume; the same summary on Ray (local, and a cluster started with
``ray start --head`` on 127.0.0.1 and stopped after); summary.csv agrees with each report.json;
index.html's thumbnails load in headless Chromium."""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import PARTS, run_cli, run_on_a_terminal

FAST = ("--points", "60", "--no-verify")
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
RAY_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}


def _rows(out: Path) -> dict[str, dict]:
    with open(out / "summary.csv", newline="") as f:
        return {r["part"]: r for r in csv.DictReader(f)}


def _parts(folder: Path, names=("ping_pong_ball", "octagon_bar")) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for n in names:
        shutil.copy(PARTS / f"{n}.step", folder / f"{n}.step")
    return folder


def _batch(*args, timeout=900, env=None):
    return subprocess.run([sys.executable, "-m", "gafd_cad", "batch", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})})


def _procs(pattern: str) -> list[int]:
    """Live processes whose command line matches ``pattern``."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                cmd = Path(f"/proc/{d}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
                state = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if state != "Z" and re.search(pattern, cmd):
                out.append(int(d))
    return out


def _when_running(pattern: str, act, timeout: float = 300.0) -> threading.Thread:
    """In the background: as soon as a process matching ``pattern`` runs, ``act(pids)`` once."""
    def watch():
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            pids = _procs(pattern)
            if pids:
                time.sleep(1.0)  # let it get into its work
                act(_procs(pattern) or pids)
                return
            time.sleep(0.1)

    th = threading.Thread(target=watch, daemon=True)
    th.start()
    return th


def _signal(sig):
    def act(pids):
        for p in pids:
            try:
                os.kill(p, sig)
            except ProcessLookupError:
                pass
    return act


def _agrees_with_report(out: Path, row: dict) -> None:
    rep = json.loads((out / row["part"] / "report.json").read_text())
    d = rep["design"]
    assert row["grasp_set"] == d["grasp_id"]
    assert float(row["epsilon"]) == pytest.approx(d["epsilon"], rel=1e-5)
    assert float(row["finger_volume_mm3"]) == pytest.approx(sum(f["volume_mm3"] for f in d["fingers"]), rel=1e-5)
    assert float(row["finger_mass_g"]) == pytest.approx(sum(f["mass_g"] for f in d["fingers"]), rel=1e-5)
    v = rep.get("verification")
    assert row["verification_verdict"] == (v["verdict"] if v else "")


@pytest.mark.xdist_group("batch")
def test_a_hanging_a_crashing_and_a_bad_part_are_rows_and_the_good_parts_are_designed(tmp_path):
    src = _parts(tmp_path / "in")
    shutil.copy(PARTS / "ping_pong_ball.step", src / "hangs.step")
    shutil.copy(PARTS / "ping_pong_ball.step", src / "crashes.step")
    (src / "garbage.step").write_bytes(os.urandom(3000))
    from gafd_cad.occ import build, step

    step.write_step([step.Component("big", build.box(np.zeros(3), np.array([150.0, 120.0, 110.0])))],
                    src / "too_big.step")  # wider than any stroke: no design (exit 7), a row with its picture
    out = tmp_path / "out"
    # a real hang (every process of that part stopped) and a real crash (SIGSEGV to the part's process)
    at = r"gafd_cad\.batch\.child " + re.escape(str(src))  # this test's own parts only
    hang = _when_running(at + r"/hangs\.step", _signal(signal.SIGSTOP))
    crash = _when_running(at + r"/crashes\.step", _signal(signal.SIGSEGV))
    r = _batch(src, "-o", out, "--jobs", "2", "--timeout-per-part", "90", *FAST, "--no-html")
    hang.join(5)
    crash.join(5)
    assert r.returncode == 0, r.stderr
    rows = _rows(out)
    assert set(rows) == {"ping_pong_ball", "octagon_bar", "hangs", "crashes", "garbage", "too_big"}
    assert rows["too_big"]["status"] == "no-design" and rows["too_big"]["exit_code"] == "7"
    assert "wider" in rows["too_big"]["reason"] and (out / "logs" / "too_big.png").stat().st_size > 1000
    for good in ("ping_pong_ball", "octagon_bar"):
        assert rows[good]["status"] == "designed" and rows[good]["exit_code"] == "0"
        _agrees_with_report(out, rows[good])
        assert (out / good / "finger_1.step").is_file()
    assert rows["hangs"]["status"] == "timeout" and "--timeout-per-part 90" in rows["hangs"]["reason"]
    assert float(rows["hangs"]["seconds"]) >= 90
    assert rows["crashes"]["status"] == "crashed" and "SIGSEGV" in rows["crashes"]["reason"]
    assert rows["garbage"]["status"] == "bad-input" and rows["garbage"]["exit_code"] == "3"
    assert "not a STEP file" in rows["garbage"]["reason"]
    for bad in ("hangs", "crashes", "garbage", "too_big"):  # nothing half-written, and a log that says why
        assert not (out / bad).exists()
        assert (out / "logs" / f"{bad}.log").is_file()
    assert not list(out.glob(".*partial*"))
    assert not _procs(r"gafd_cad\.batch\.child " + re.escape(str(src))), "a part's process outlived the batch"


@pytest.mark.xdist_group("batch")
def test_resume_redoes_nothing_then_only_the_edited_part_and_index_html_loads(tmp_path):
    src = _parts(tmp_path / "in")
    manifest = tmp_path / "parts.csv"
    manifest.write_text("part,gripper,points\nin/ping_pong_ball.step,robotiq_2f85,40\nin/octagon_bar.step,,\n")
    out = tmp_path / "out"
    r = _batch(manifest, "-o", out, "--jobs", "2", *FAST)
    assert r.returncode == 0, r.stderr
    first = _rows(out)
    assert all(x["status"] == "designed" for x in first.values()), first
    for row in first.values():
        _agrees_with_report(out, row)
    ball = json.loads((out / "ping_pong_ball" / "report.json").read_text())
    assert ball["synthesis"]["points"] == 40  # the manifest's own column
    assert json.loads((out / "octagon_bar" / "report.json").read_text())["synthesis"]["points"] == 60
    stamps = {n: (out / n / "report.json").stat().st_mtime_ns for n in first}

    r = _batch(manifest, "-o", out, "--jobs", "2", "--resume", *FAST)
    assert r.returncode == 0 and "2 done before, skipped by --resume" in r.stdout, r.stdout + r.stderr
    assert _rows(out) == first
    assert {n: (out / n / "report.json").stat().st_mtime_ns for n in first} == stamps

    text = (src / "octagon_bar.step").read_text()
    (src / "octagon_bar.step").write_text(text.replace("ISO-10303-21;", "ISO-10303-21;\n/* edited */", 1))
    r = _batch(manifest, "-o", out, "--jobs", "2", "--resume", *FAST)
    assert r.returncode == 0 and "1 done before" in r.stdout, r.stdout + r.stderr
    assert (out / "ping_pong_ball" / "report.json").stat().st_mtime_ns == stamps["ping_pong_ball"]
    assert (out / "octagon_bar" / "report.json").stat().st_mtime_ns != stamps["octagon_bar"]
    assert _rows(out)["octagon_bar"]["status"] == "designed"

    page = (out / "index.html").read_text()
    assert page.count("<tr>") == 1 + 2 and 'href="ping_pong_ball/report.html"' in page
    if CHROMIUM:
        d = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                            "--disable-background-networking", "--disable-component-update", "--disable-sync",
                            f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000", "--dump-dom",
                            (out / "index.html").as_uri()], capture_output=True, text=True, timeout=120)
        m = re.search(r'data-images="(\d+)/(\d+)"', d.stdout)
        assert m and m.group(1) == m.group(2) == "2", d.stderr[-2000:]


@pytest.mark.xdist_group("batch")
def test_bad_batch_command_lines_are_one_line_and_write_nothing(tmp_path):
    ball = PARTS / "ping_pong_ball.step"
    out = tmp_path / "out"
    cases = [
        ((tmp_path / "missing", "-o", out), 3, r"does not exist"),
        ((tmp_path, "-o", out), 3, r"no \.step or \.stp files"),
        ((ball, "-o", out, "--pionts", "5"), 2, r"unrecognized argument: --pionts"),
        ((ball, "-o", out, "--timeout", "5"), 2, r"use --timeout-per-part"),
        ((ball, "-o", out, "--points", "-3"), 2, r"--points"),
        ((ball, "robotiq_2f58", "-o", out), 5, r"unknown gripper template 'robotiq_2f58'.*robotiq_2f85"),
        ((ball, "-o", out, "--ray", "127.0.0.1:1"), 12, r"could not join the Ray cluster at 127.0.0.1:1"),
    ]
    (tmp_path / "m.csv").write_text("part,colour\nx.step,red\n")
    cases.append(((tmp_path / "m.csv", "-o", out), 2, r"unknown column\(s\) colour"))
    for args, code, pattern in cases:
        r = _batch(*args, timeout=120)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == code and len(lines) == 1 and re.search(pattern, lines[0]), (args, r.returncode, r.stderr)
        assert "Traceback" not in r.stderr and not out.exists(), args
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if not os.access(locked, os.W_OK):  # root writes anyway
            r = _batch(ball, "-o", locked / "o", timeout=120)
            assert r.returncode == 9 and "cannot write" in r.stderr
    finally:
        locked.chmod(0o700)


def test_a_task_on_another_node_ships_its_files_and_its_folder(tmp_path):
    """The Ray task on a node without the driver's files: the part's bytes in, its folder back."""
    from gafd_cad.batch import rayrun, worker

    part = (PARTS / "ping_pong_ball.step").read_bytes()
    task = worker.Task("ball", ("/nowhere/ping_pong_ball.step", *FAST, "--no-html", "--workers", "1"), 300, 4096)
    o, archive, log = rayrun.run_shipped(task, {0: ("ping_pong_ball.step", part)}, "test")
    assert o.code == 0 and archive and o.peak_mb > 50, log.decode()[-2000:]
    out = tmp_path / "out"
    out.mkdir()
    rayrun.unpack(out, "ball", archive, log)
    rep = json.loads((out / "ball" / "report.json").read_text())
    assert rep["output"] == str((out / "ball").resolve()) and (out / "ball" / "finger_2.step").is_file()
    assert (out / "logs" / "ball.log").read_bytes() == log
    assert [p.name for p in out.iterdir()] and not list(out.glob(".ball-*"))


def _killer(killed: list):
    """An action that SIGKILLs the Ray worker (the parent of the part's process) running a part."""
    def kill(pids):
        for p in pids:
            ppid = int(Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[1])
            cmd = Path(f"/proc/{ppid}/cmdline").read_text(errors="replace")
            if "gafd_cad.batch.child" not in cmd:
                killed.append((ppid, cmd))
                os.kill(ppid, signal.SIGKILL)
                return
    return kill


def _ray_processes(temp: str) -> list[int]:
    return _procs(re.escape(temp))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening_not_on_loopback(pids: set[int]) -> list[str]:
    """Listening TCP sockets of ``pids`` bound to anything but the loopback address."""
    r = subprocess.run(["ss", "-Hltnp"], capture_output=True, text=True)
    bad = []
    for line in r.stdout.splitlines():
        own = {int(p) for p in re.findall(r"pid=(\d+)", line)}
        local = line.split()[3] if len(line.split()) > 3 else ""
        if own & pids and not re.match(r"(127\.0\.0\.1|\[::ffff:127\.0\.0\.1\]|\[::1\]):", local):
            bad.append(line)
    return bad


@pytest.mark.xdist_group("ray")
def test_ray_local_gives_the_summary_of_the_local_pool_and_retries_a_killed_worker(tmp_path):
    pytest.importorskip("ray")
    src = _parts(tmp_path / "in")
    local, viaray = tmp_path / "local", tmp_path / "ray"
    r = _batch(src, "-o", local, "--jobs", "2", *FAST, "--no-html")
    assert r.returncode == 0, r.stderr
    # kill the Ray worker (the parent of the part's process) running the ball once: Ray runs it again
    killed: list[int] = []

    kill_worker = _killer(killed)
    th = _when_running(r"gafd_cad\.batch\.child " + re.escape(str(src)) + r"/ping_pong_ball\.step", kill_worker)
    # one core: the second part's task is submitted when the first finishes (the window of tasks in flight)
    r = _batch(src, "-o", viaray, "--jobs", "1", "--ray", "local", *FAST, "--no-html")
    th.join(5)
    assert r.returncode == 0, r.stderr
    assert killed, "no Ray worker was found to kill"
    a, b = _rows(local), _rows(viaray)
    drop = ("seconds", "worker", "peak_memory_mb", "file")
    assert {n: {k: v for k, v in x.items() if k not in drop} for n, x in a.items()} == \
           {n: {k: v for k, v in x.items() if k not in drop} for n, x in b.items()}
    assert all(x["worker"].split(":")[1].startswith("ray-") for x in b.values())
    rec = json.loads((viaray / ".gafd-batch" / "records" / "ping_pong_ball.json").read_text())
    assert rec["tries"] == 2 and rec["status"] == "designed", (killed, r.stderr)
    time.sleep(2)
    assert not _procs(r"raylet|gcs_server|ray::"), "the local Ray instance outlived the batch"


@pytest.mark.xdist_group("ray")
def test_batch_on_a_ray_cluster_on_loopback_then_the_cluster_is_stopped(tmp_path):
    pytest.importorskip("ray")
    ray_bin = Path(sys.executable).parent / "ray"
    temp = tempfile.mkdtemp(prefix="gr", dir="/tmp")  # Ray's socket paths must stay short
    port = _free_port()
    env = {**os.environ, **RAY_ENV}
    start = subprocess.run([str(ray_bin), "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
                            "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
                            f"--temp-dir={temp}"], capture_output=True, text=True, env=env, timeout=120)
    try:
        assert start.returncode == 0, start.stderr[-2000:]
        pids = set(_ray_processes(temp))
        assert pids and not _listening_not_on_loopback(pids)
        src = _parts(tmp_path / "in", ("ping_pong_ball",))
        shutil.copy(PARTS / "ping_pong_ball.step", src / "killed_twice.step")
        out = tmp_path / "out"
        killed: list = []
        pattern = r"gafd_cad\.batch\.child " + re.escape(str(src)) + r"/killed_twice\.step"

        def twice():  # the worker of the first try, then the worker of the retry
            for _ in range(2):
                th = _when_running(pattern, _killer(killed))
                th.join(300)
                while _procs(pattern):
                    time.sleep(0.1)
        th = threading.Thread(target=twice, daemon=True)
        th.start()
        r = _batch(src, "-o", out, "--ray", f"127.0.0.1:{port}", "--jobs", "2", *FAST, "--no-html", env=RAY_ENV)
        th.join(5)
        assert r.returncode == 0, r.stderr
        rows = _rows(out)
        assert rows["ping_pong_ball"]["status"] == "designed"
        _agrees_with_report(out, rows["ping_pong_ball"])
        assert len(killed) == 2, killed
        lost = rows["killed_twice"]
        assert lost["status"] == "worker-lost" and "died twice (retried once)" in lost["reason"], lost
        assert not (out / "killed_twice").exists()
    finally:
        subprocess.run([str(ray_bin), "stop", "--force"], capture_output=True, env=env, timeout=120)
        t_end = time.monotonic() + 30
        while _ray_processes(temp) and time.monotonic() < t_end:
            time.sleep(0.5)
        left = _ray_processes(temp)
        shutil.rmtree(temp, ignore_errors=True)
    assert not left, f"Ray processes left after ray stop: {left}"


def test_batch_help_names_the_exit_codes():
    r = run_cli("batch", "--help")
    assert r.returncode == 0 and "12 Ray not installed" in r.stdout and "--timeout-per-part" in r.stdout


@pytest.mark.xdist_group("batch")
def test_ctrl_c_stops_the_batch_and_leaves_the_finished_parts(tmp_path):
    src = _parts(tmp_path / "in", ("octagon_bar",))
    for n in ("zz_1", "zz_2"):
        shutil.copy(PARTS / "ping_pong_ball.step", src / f"{n}.step")
    out = tmp_path / "out"
    # SIGINT as at a terminal: a process started in the background by a shell inherits it ignored
    p = subprocess.Popen([sys.executable, "-m", "gafd_cad", "batch", str(src), "-o", str(out), "--jobs", "1", *FAST,
                          "--no-html"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t_end = time.monotonic() + 300
    while time.monotonic() < t_end and not list((out / ".gafd-batch" / "records").glob("*.json")):
        time.sleep(0.2)
    time.sleep(3)  # the second part is under way
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130 and "batch interrupted; the 1 part(s) done are in" in err, err
    rows = _rows(out)
    done = [n for n, x in rows.items() if x["status"] == "designed"]
    assert len(done) == 1 and (out / done[0] / "report.json").is_file()
    assert all(x["status"] == "interrupted" for n, x in rows.items() if n not in done)
    assert not list(out.glob(".*partial*")) and not _procs(r"gafd_cad\.batch\.child " + re.escape(str(src)))
    assert sorted(q.name for q in out.iterdir() if not q.name.startswith(".")) == sorted(
        [done[0], "index.html", "logs", "summary.csv"])


def test_a_progress_bar_over_the_parts_on_a_terminal(tmp_path):
    (tmp_path / "a.step").write_text("not a step file")
    (tmp_path / "b.step").write_text("nor this one")
    code, _, text = run_on_a_terminal(["batch", tmp_path, "-o", tmp_path / "out"])
    assert code == 0 and "gafd-cad batch" in text and "2/2" in text, text
    assert re.search(r"\[\d\d:\d\d<\d\d:\d\d", text) and ("part/s" in text or "s/part" in text), text  # elapsed<ETA



def test_inputs_folders_files_and_a_manifest_with_unique_folder_names(tmp_path):
    from gafd_cad.batch.cli import split
    from gafd_cad.batch.inputs import collect
    from gafd_cad.errors import UsageError

    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        shutil.copy(PARTS / "ping_pong_ball.step", tmp_path / sub / "ball.STEP")
    (tmp_path / "a" / "notes.txt").write_text("not a part")
    (tmp_path / "m.csv").write_text("Part,Grasp,part material,rest,fixture\na/ball.STEP,internal,pla,,\n"
                                    "b/ball.STEP,,,stable:2,Yes\n")
    jobs = collect([str(tmp_path / "a"), str(tmp_path / "b"), str(tmp_path / "m.csv")])
    assert [j.name for j in jobs] == ["a__ball", "b__ball", "a__ball__2", "b__ball__2"]
    assert jobs[2].path == tmp_path / "a" / "ball.STEP" and jobs[2].options == ("--grasp", "internal",
                                                                                 "--part-material", "pla")
    assert jobs[3].options == ("--rest", "stable:2", "--fixture")  # a resting pose and a fixture, per part
    (tmp_path / "bad.csv").write_text("part,fixture\na/ball.STEP,maybe\n")
    with pytest.raises(UsageError, match=r"fixture 'maybe' on line 2; write yes or no"):
        collect([str(tmp_path / "bad.csv")])
    assert jobs[2].argv(("--points", "60"), "onrobot_rg2") == [str(tmp_path / "a" / "ball.STEP"), "onrobot_rg2",
                                                              "--points", "60", "--grasp", "internal",
                                                              "--part-material", "pla"]
    own, common = split(["dir", "-o", "out", "--jobs", "2", "--points", "60", "--no-verify", "--trials=5",
                         "--resume", "robotiq_2f85"])
    assert own == ["dir", "-o", "out", "--jobs", "2", "--resume", "robotiq_2f85"]
    assert common == ["--points", "60", "--no-verify", "--trials=5"]
    with pytest.raises(UsageError, match="use --timeout-per-part"):
        split(["dir", "-o", "out", "--timeout", "5"])


@pytest.mark.xdist_group("batch")
def test_a_part_that_stops_at_its_time_limit_names_the_batch_option_and_has_a_picture(tmp_path):
    """A part that stops itself at --timeout-per-part (the main command's own --timeout, exit 10):
    its row names the batch's option, not the main command's, and the index gets a picture of the
    part (it loaded); nothing of it is half-written."""
    out = tmp_path / "out"
    r = _batch(PARTS / "ping_pong_ball.step", "-o", out, "--timeout-per-part", "4", "--no-verify", timeout=300)
    assert r.returncode == 0, r.stderr
    row = _rows(out)["ping_pong_ball"]
    assert row["status"] == "timeout" and row["exit_code"] == "10", row
    assert "--timeout-per-part 4 s" in row["reason"] and "--timeout 4" not in row["reason"], row["reason"]
    assert (out / "logs" / "ping_pong_ball.png").stat().st_size > 1000
    assert not (out / "ping_pong_ball").exists()
    assert 'src="logs/ping_pong_ball.png"' in (out / "index.html").read_text()
