"""``gafd-cad serve`` over HTTP: uploads refused with the command line's one-line messages, no
path traversal, the upload limit, the token, jobs that survive a restart, cancel, a crashed or
overrun job that says why, and a server that stops and leaves nothing behind.  Every server here
binds 127.0.0.1."""

from __future__ import annotations

import io
import json
import os
import signal
import socket
import subprocess
import sys
import time
import zipfile

import pytest
from conftest import PARTS, ROOT
from servekit import Server, free_port, job_processes

from gafd_cad.batch.worker import session_pids
from gafd_cad.occ import step, topo
from gafd_cad.serve.cli import exposure_warning

pytestmark = pytest.mark.xdist_group("serve")
BALL, CAP = PARTS / "ping_pong_ball.step", PARTS / "emergency_lamp_cap.step"


def test_bad_uploads_get_one_line_and_leave_nothing(tmp_path):
    srv = Server(tmp_path / "data", "--max-upload-mb", "0.1", "--max-faces", "5")
    try:
        status, body = srv.upload(b"hello, not a part\n", "bracket.step")
        assert status == 422 and body["error"].startswith("part file bracket.step is not a STEP file"), body
        status, body = srv.upload(BALL, "ball.step", grasp="sideways")
        assert status == 400 and "grasp 'sideways' is not one of auto, external, internal" in body["error"]
        status, body = srv.upload(BALL, "ball.step", trials="many")
        assert status == 400 and "trials must be a whole number" in body["error"]
        status, body = srv.upload(CAP, "cap.step")  # 211 kB against a 0.1 MB limit
        assert status == 413 and "larger than this server's limit of 0.1 MB" in body["error"], body
        status, body = srv.upload(PARTS / "flange_hub.step", "hub.step")  # 34 kB, 12 faces
        assert status == 422 and "the part has 12 faces, more than the 5 this server accepts" in body["error"], body
        # an uploaded gripper file is read safely and checked like the command line's
        evil = b"name: !!python/object/apply:os.system ['touch pwned']\n"
        status, body = srv.upload(BALL, "ball.step", gripper="upload", gripper_yaml=evil)
        assert status == 422 and "unsafe or unknown YAML tag" in body["error"] and "the gripper file" in body["error"]
        assert str(srv.data) not in body["error"] and not list(srv.data.rglob("pwned")), body
        status, body = srv.upload(BALL, "ball.step", gripper="upload")
        assert status == 400 and "choose the gripper's YAML file" in body["error"]
        ok, _ = srv.json("/api/jobs")
        assert ok == 200 and srv.json("/api/jobs")[1]["jobs"] == []
        assert list((srv.data / "jobs").iterdir()) == [], "a refused upload left files"
        # a body larger than the limit is refused however it is sent (here with no Content-Length)
        c = socket.create_connection(("127.0.0.1", srv.port), timeout=30)
        c.sendall(b"POST /api/jobs HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n"
                  b"Content-Type: multipart/form-data; boundary=b\r\n\r\n")
        head = b'--b\r\nContent-Disposition: form-data; name="part"; filename="big.step"\r\n\r\n'
        c.sendall(b"%x\r\n" % len(head) + head + b"\r\n")
        chunk = b"x" * 65536
        try:
            for _ in range(48):  # 3 MB: past the limit and the form's allowance
                c.sendall(b"%x\r\n" % len(chunk) + chunk + b"\r\n")
        except OSError:
            pass
        answer = c.recv(4096)
        c.close()
        assert answer.startswith(b"HTTP/1.1 413"), answer[:200]
    finally:
        srv.stop()


def test_a_job_runs_downloads_survives_a_restart_and_paths_never_escape(tmp_path):
    data = tmp_path / "data"
    srv = Server(data)
    try:
        template = (ROOT / "templates" / "grippers" / "robotiq_2f85.yaml").read_bytes()  # as a user's own file
        status, body = srv.upload(BALL, "../../../etc/passwd.step", gripper="upload", gripper_yaml=template, trials="2")
        assert status == 201, body
        job_id = body["id"]
        assert not (tmp_path / "etc").exists() and (data / "jobs" / job_id / "part.step").is_file()
        job = srv.wait(job_id, timeout_s=600)
        assert job["state"] == "done", job
        assert job["part_name"] == "passwd.step"
        s = job["summary"]
        assert s["gripper"] == "Robotiq 2F-85" and (data / "jobs" / job_id / "gripper.yaml").read_bytes() == template
        assert s["clash"] == "clear" and s["payload_ok"] and s["verdict"] in ("pass", "fail", "inconclusive")
        assert s["trials"] == 2 and len(s["fingers"]) == 2
        assert {"finger_1.step", "finger_2.step", "finger_1.stl", "assembly.step", "report.html", "view.glb",
                "fingers.zip", "sim/trials.svg"} <= set(job["files"])
        status, headers, step_bytes = srv.request("GET", f"/jobs/{job_id}/files/finger_1.step")
        assert status == 200 and "attachment" in headers["content-disposition"]
        assert 'filename="passwd_finger_1.step"' in headers["content-disposition"]
        f = tmp_path / "finger_1.step"
        f.write_bytes(step_bytes)
        solids = topo.subshapes(step.read_step(f).shape, "solid")
        assert len(solids) == 1 and topo.is_valid(solids[0])
        assert topo.volume_props(solids[0])[0] == pytest.approx(s["fingers"][0]["volume_mm3"], rel=1e-6)
        status, _, z = srv.request("GET", f"/jobs/{job_id}/files/fingers.zip")
        names = zipfile.ZipFile(io.BytesIO(z)).namelist()
        assert status == 200 and "gafd_out/finger_2.step" in names and "gafd_out/report.json" in names
        status, headers, glb = srv.request("GET", f"/jobs/{job_id}/files/view.glb")
        assert status == 200 and glb[:4] == b"glTF" and headers["content-type"] == "model/gltf-binary"
        secret = (data / "jobs.sqlite3").read_bytes()[:16]
        for path in (f"/jobs/{job_id}/files/../../../jobs.sqlite3", f"/jobs/{job_id}/files/%2e%2e/%2e%2e/jobs.sqlite3",
                     f"/jobs/{job_id}/files/..%2f..%2fjobs.sqlite3", f"/jobs/{job_id}/files/run.log",
                     f"/jobs/{job_id}/files/part.step", f"/jobs/{job_id}/files//etc/passwd",
                     f"/jobs/{job_id}/files/out/finger_1.step", "/jobs/..%2fjobs.sqlite3/files/x",
                     "/static/../store.py", "/static/%2e%2e/store.py", "/api/jobs/../../jobs.sqlite3"):
            status, _, got = srv.request("GET", path)
            assert status in (400, 404) and secret not in got and b"def " not in got, (path, status, got[:80])
        status, _, page = srv.request("GET", "/jobs")
        assert status == 200 and b"<table id=\"jobs\">" in page
    finally:
        srv.stop()
    srv = Server(data)  # the history survives a restart
    try:
        status, listing = srv.json("/api/jobs")
        assert [j["id"] for j in listing["jobs"]] == [job_id] and listing["jobs"][0]["state"] == "done"
        status, _, again = srv.request("GET", f"/jobs/{job_id}/files/finger_1.step")
        assert status == 200 and again == step_bytes
        # cancel a running job: its processes are gone, the record says so
        status, body = srv.upload(CAP, "cap.step", grasp="internal", trials="50")
        assert status == 201
        srv.wait(body["id"], states=("running",), timeout_s=120)
        time.sleep(2)
        assert job_processes(data), "the running job has no process"
        status, _, answer = srv.request("POST", f"/api/jobs/{body['id']}/cancel")
        assert status == 200, answer
        job = srv.wait(body["id"], timeout_s=60)
        assert job["state"] == "cancelled" and "cancelled" in job["message"]
        assert not job_processes(data)
        assert srv.request("POST", f"/api/jobs/{body['id']}/cancel")[0] == 409
    finally:
        took = srv.stop()
    assert took < 20


def test_a_crashed_or_overrun_job_says_why(tmp_path):
    data = tmp_path / "data"
    # 20 s: long enough that the crashing job is still running when the test looks for its worker on a
    # loaded machine (6 s was not, in CI at 69ddacb), far too short for the cap's 50 verified picks
    srv = Server(data, "--job-timeout", "20")
    try:
        status, crash = srv.upload(BALL, "ball.step", trials="50")
        status, slow = srv.upload(CAP, "cap.step", grasp="internal", trials="50")
        srv.wait(crash["id"], states=("running",), timeout_s=60)
        folder = str((data / "jobs" / crash["id"]).resolve())
        leader = None
        end = time.monotonic() + 30
        while leader is None and time.monotonic() < end:  # the run's session leader, then its forked worker
            for pid in job_processes(data):
                if os.readlink(f"/proc/{pid}/cwd") == folder and os.getsid(pid) == pid:
                    leader = pid
            time.sleep(0.1)
        assert leader, "no process for the job"
        work = [p for p in session_pids(leader) if p != leader and
                open(f"/proc/{p}/stat").read().rsplit(")", 1)[1].split()[1] == str(leader)]
        assert work, "the run forked no worker"
        os.kill(work[0], signal.SIGSEGV)
        job = srv.wait(crash["id"], timeout_s=60)
        assert job["state"] == "failed" and "crashed" in job["message"] and "SIGSEGV" in job["message"], job
        job = srv.wait(slow["id"], timeout_s=120)
        assert job["state"] == "failed" and "--job-timeout 20 s" in job["message"], job
        assert str(data) not in job["message"]
    finally:
        srv.stop()


def test_the_token_guards_every_route(tmp_path):
    srv = Server(tmp_path / "data", "--token", "s3cret-token")
    try:
        for path in ("/", "/jobs", "/api/options", "/api/jobs", "/static/app.css", "/static/vendor/three/LICENSE"):
            status, _, body = srv.request("GET", path)
            assert status == 401 and b"token" in body, path
        assert srv.request("GET", "/api/options", headers={"Authorization": "Bearer wrong"})[0] == 401
        assert srv.request("GET", "/api/options", headers={"Authorization": "Bearer s3cret-token"})[0] == 200
        status, headers, _ = srv.request("GET", "/?token=s3cret-token")
        assert status == 200 and "gafd_token=s3cret-token" in headers["set-cookie"]
        assert srv.request("GET", "/static/app.css", headers={"Cookie": "gafd_token=s3cret-token"})[0] == 200
        assert srv.request("POST", "/api/jobs", b"x", headers={"Content-Type": "text/plain"})[0] == 401
    finally:
        srv.stop()


def test_an_open_address_warns_and_a_busy_port_or_bad_folder_is_one_line(tmp_path):
    assert "no authentication" in exposure_warning("0.0.0.0", None)
    assert "--token" in exposure_warning("192.168.1.20", None)
    assert exposure_warning("0.0.0.0", "t") == "" and exposure_warning("127.0.0.1", None) == ""
    assert exposure_warning("localhost", None) == "" and exposure_warning("::1", None) == ""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "gafd_cad", "serve", "--port", str(port), "--data", str(tmp_path / "d")],
                           capture_output=True, text=True, timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 13 and len(lines) == 1 and f"cannot listen on 127.0.0.1:{port}" in lines[0], r.stderr
    (tmp_path / "file").write_text("x")
    r = subprocess.run([sys.executable, "-m", "gafd_cad", "serve", "--port", str(free_port()), "--data",
                        str(tmp_path / "file")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 13 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_the_options_list_the_library(tmp_path):
    srv = Server(tmp_path / "data")
    try:
        status, opts = srv.json("/api/options")
        names = {g["name"] for g in opts["grippers"]}
        assert status == 200 and {"robotiq_2f85", "onrobot_rg2", "franka_hand"} <= names
        assert opts["default_gripper"] in names and "abs" in opts["materials"]
        assert all(g["stroke_per_jaw_mm"] > 0 and g["grip_force_n"][1] > g["grip_force_n"][0] for g in opts["grippers"])
        assert json.loads(json.dumps(opts)) == opts
    finally:
        srv.stop()


def test_the_forms_rest_and_fixture_reach_the_run_and_a_bad_one_is_refused(tmp_path):
    """The upload form's resting pose and fixture become the main command's --rest and --fixture
    (parsed by its own parser); a resting pose not in the list is a 400, not a job."""
    from gafd_cad.cliargs import build_parser
    from gafd_cad.serve.app import BadUpload, options, settings_from
    from gafd_cad.serve.jobs import Limits, job_argv
    from gafd_cad.serve.store import Job

    opts = options()
    form = {"gripper": opts["default_gripper"], "rest": "stable:2", "fixture": "on", "trials": "5"}
    s = settings_from(form, opts)
    args = build_parser().parse_args(job_argv(Job("j1", 0.0, "p.step", s), tmp_path, Limits()))
    assert args.rest == "stable:2" and args.fixture and args.trials == 5
    plain = build_parser().parse_args(job_argv(Job("j2", 0.0, "p.step", settings_from({}, opts)), tmp_path, Limits()))
    assert plain.rest == "model" and not plain.fixture  # the defaults: the file's pose, free on the table
    with pytest.raises(BadUpload, match=r"rest 'upside down' is not one of model, stable"):
        settings_from({**form, "rest": "upside down"}, opts)
