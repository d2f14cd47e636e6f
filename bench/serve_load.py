"""Ten uploads at once to ``gafd-cad serve --jobs 2`` against ten command-line runs of the same
part one after the other, in one command on this machine: prints both wall times and their
ratio (the issue asks for at most 1.15), and checks that every upload finished with a design.

    python bench/serve_load.py                       # the ball, 10 uploads, --trials 10
    python bench/serve_load.py --part parts/emergency_lamp_cap.step --grasp internal --md bench/results/serve_load.md

Each command-line run gets a cache folder of its own (XDG_CACHE_HOME), as each server job does,
so neither reuses the other runs' collision geometry or picks.  The server binds 127.0.0.1 and
is stopped at the end.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def cli_runs(part: Path, n: int, trials: int, grasp: str, tmp: Path) -> tuple[float, list[int]]:
    t0, codes = time.monotonic(), []
    for i in range(n):
        env = dict(os.environ, XDG_CACHE_HOME=str(tmp / f"cli-cache-{i}"))
        r = subprocess.run([sys.executable, "-m", "gafd_cad", str(part), "-o", str(tmp / f"cli-{i}"), "--trials",
                            str(trials), "--grasp", grasp, "-q"], env=env, capture_output=True, text=True)
        codes.append(r.returncode)
        print(f"  cli run {i + 1}/{n}: exit {r.returncode} at {time.monotonic() - t0:.0f} s", flush=True)
    return time.monotonic() - t0, codes


def _post(port: int, part: Path, trials: int, grasp: str) -> dict:
    b = uuid.uuid4().hex
    fields = {"trials": str(trials), "grasp": grasp}
    body = b"".join(f'--{b}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode() for k, v in fields.items())
    body += (f'--{b}\r\nContent-Disposition: form-data; name="part"; filename="{part.name}"\r\n\r\n'.encode()
             + part.read_bytes() + f"\r\n--{b}--\r\n".encode())
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=300)
    c.request("POST", "/api/jobs", body, {"Content-Type": f"multipart/form-data; boundary={b}"})
    r = c.getresponse()
    return {"status": r.status, **json.loads(r.read())}


def _get(port: int, path: str) -> dict:
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    c.request("GET", path)
    return json.loads(c.getresponse().read())


def server_runs(part: Path, n: int, jobs: int, trials: int, grasp: str, tmp: Path) -> tuple[float, list[dict]]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "gafd_cad", "serve", "--port", str(port), "--jobs", str(jobs),
                             "--data", str(tmp / "serve")], stdin=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        for _ in range(300):
            try:
                _get(port, "/api/options")
                break
            except OSError:
                time.sleep(0.3)
        t0 = time.monotonic()
        answers: list[dict] = [{}] * n

        def one(i):
            answers[i] = _post(port, part, trials, grasp)

        threads = [threading.Thread(target=one, args=(i,)) for i in range(n)]  # all at once
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        ids = [a.get("id") for a in answers]
        assert all(a.get("status") == 201 for a in answers), answers
        while True:
            states = [_get(port, f"/api/jobs/{i}") for i in ids]
            if all(s["state"] in ("done", "failed", "cancelled") for s in states):
                break
            time.sleep(1.0)
        took = time.monotonic() - t0
        listing = _get(port, "/api/jobs")["jobs"]
        assert {j["id"] for j in listing} == set(ids), "a job was lost"
        return took, states
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=60)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", type=Path, default=ROOT / "parts" / "ping_pong_ball.step")
    ap.add_argument("--grasp", default="auto")
    ap.add_argument("-n", type=int, default=10)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--md", type=Path)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="gafd-serve-load-") as d:
        tmp = Path(d)
        print(f"{a.n} command-line runs of {a.part.name}, one after the other:", flush=True)
        cli_s, codes = cli_runs(a.part, a.n, a.trials, a.grasp, tmp)
        print(f"{a.n} uploads at once to gafd-cad serve --jobs {a.jobs}:", flush=True)
        srv_s, states = server_runs(a.part, a.n, a.jobs, a.trials, a.grasp, tmp)
    done = sum(s["state"] == "done" for s in states)
    ratio = srv_s / cli_s
    lines = [f"part {a.part.name}, --grasp {a.grasp}, --trials {a.trials}, {os.cpu_count()} cores",
             f"command line: {a.n} runs one after the other in {cli_s:.1f} s (exit codes {sorted(set(codes))})",
             f"serve --jobs {a.jobs}: {a.n} uploads at once, {done} done, none lost, all finished in {srv_s:.1f} s "
             f"(job times {min(s['seconds'] for s in states):.0f} to {max(s['seconds'] for s in states):.0f} s)",
             f"ratio serve / command line: {ratio:.3f} (the issue asks for at most 1.15)"]
    print("\n".join(lines))
    if a.md:
        a.md.write_text("# Ten uploads at once against ten command-line runs\n\n`python bench/serve_load.py "
                        + " ".join(sys.argv[1:]) + "`\n\n" + "\n".join(f"- {ln}" for ln in lines) + "\n")
    return 0 if done == a.n and ratio <= 1.15 and set(codes) == {0} else 1


if __name__ == "__main__":
    sys.exit(main())
