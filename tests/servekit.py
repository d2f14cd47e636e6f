"""A ``gafd-cad serve`` for a test: started in its own session on 127.0.0.1 at a free port,
stopped with SIGTERM, and checked to leave no process behind."""

from __future__ import annotations

import http.client
import json
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

from gafd_cad.batch.worker import session_pids


#: ``gafd-cad`` that the kernel kills if the test's process dies first (a killed test run leaves
#: no server: its jobs die with it too, as batch parts do)
_DIES_WITH_THE_TEST = ("import sys; from gafd_cad.options import die_with_parent; die_with_parent(); "
                       "from gafd_cad.cli import main; sys.exit(main(sys.argv[1:]))")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, data: Path, *args: str, wait_s: float = 90.0):
        self.data = Path(data)
        self.port = free_port()
        self.log = self.data.parent / f"serve-{self.port}.log"
        self.data.parent.mkdir(parents=True, exist_ok=True)
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _DIES_WITH_THE_TEST, "serve", "--host", "127.0.0.1", "--port", str(self.port),
             "--data", str(self.data), *args],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=open(self.log, "w"), start_new_session=True)
        end = time.monotonic() + wait_s
        while time.monotonic() < end:
            assert self.proc.poll() is None, self.log.read_text()
            try:
                if self.request("GET", "/api/options", headers=self.auth)[0] in (200, 401):
                    return
            except OSError:
                pass
            time.sleep(0.3)
        self.stop()
        raise AssertionError(f"the server did not answer within {wait_s} s: {self.log.read_text()}")

    auth: dict = {}

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def request(self, method: str, path: str, body: bytes | None = None, headers: dict | None = None,
                timeout: float = 60.0) -> tuple[int, dict, bytes]:
        """A raw HTTP request (the path is sent exactly as given: nothing normalises it)."""
        c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        try:
            c.request(method, path, body=body, headers=headers or {})
            r = c.getresponse()
            return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
        finally:
            c.close()

    def json(self, path: str, **kw) -> tuple[int, dict]:
        status, _, body = self.request("GET", path, headers=self.auth, **kw)
        return status, json.loads(body)

    def upload(self, part: Path | bytes, filename: str = "part.step", gripper_yaml: bytes | None = None,
               **fields) -> tuple[int, dict]:
        boundary = uuid.uuid4().hex
        data = part if isinstance(part, bytes) else Path(part).read_bytes()
        chunks = []
        if gripper_yaml is not None:
            chunks.append(f'--{boundary}\r\nContent-Disposition: form-data; name="gripper_file"; filename="g.yaml"\r\n'
                          f'Content-Type: application/x-yaml\r\n\r\n'.encode() + gripper_yaml + b"\r\n")
        for k, v in fields.items():
            chunks.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode())
        chunks.append(f'--{boundary}\r\nContent-Disposition: form-data; name="part"; filename="{filename}"\r\n'
                      f'Content-Type: application/octet-stream\r\n\r\n'.encode() + data + b"\r\n")
        chunks.append(f"--{boundary}--\r\n".encode())
        status, _, body = self.request("POST", "/api/jobs", b"".join(chunks),
                                       {**self.auth, "Content-Type": f"multipart/form-data; boundary={boundary}"})
        return status, json.loads(body)

    def wait(self, job_id: str, states=("done", "failed", "cancelled"), timeout_s: float = 600.0) -> dict:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            status, job = self.json(f"/api/jobs/{job_id}")
            assert status == 200, job
            if job["state"] in states:
                return job
            time.sleep(0.5)
        raise AssertionError(f"job {job_id} still {job['state']} after {timeout_s} s")

    def stop(self, within_s: float = 40.0) -> float:
        """SIGTERM; returns the seconds it took; asserts nothing of its session is left."""
        t0 = time.monotonic()
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=within_s)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
                raise AssertionError(f"the server did not stop within {within_s} s of SIGTERM")
        took = time.monotonic() - t0
        assert self.proc.returncode == 0, (self.proc.returncode, self.log.read_text())  # a stop is not an error
        assert "gafd-cad serve: stopped" in self.log.read_text() and "Traceback" not in self.log.read_text()
        left = session_pids(self.proc.pid)
        for pid in left:
            os.kill(pid, signal.SIGKILL)
        assert not left, f"the server left processes behind: {left}"
        assert not job_processes(self.data), "a job's process outlived the server"
        return took


def job_processes(data: Path) -> list[int]:
    """The live processes working in a job folder of ``data`` (a job runs with its folder as cwd)."""
    root = str(Path(data).resolve() / "jobs")
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                if os.readlink(f"/proc/{d}/cwd").startswith(root):
                    with open(f"/proc/{d}/stat") as f:
                        if f.read().rsplit(")", 1)[1].split()[0] != "Z":
                            out.append(int(d))
            except OSError:
                pass
    return out
