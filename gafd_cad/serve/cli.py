"""``gafd-cad serve``: the design flow as a local web page (upload a STEP, watch the run, turn the
result in 3D, download the fingers), on Starlette and uvicorn, bound to 127.0.0.1 by default."""

from __future__ import annotations

import argparse
import ipaddress
import logging
import os
import socket
import sqlite3
import sys
from pathlib import Path

from ..cliargs import _Parser, _positive_float, _positive_int
from ..errors import ServeError


def build_serve_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gafd-cad serve", description="The design flow as a web page on this machine: upload a "
                "part, choose the gripper, watch the design, turn it in 3D, download the fingers.",
                epilog="exit codes: 0 stopped (Ctrl-C or SIGTERM), 2 bad command line, 13 the address cannot be "
                       "listened on or the data folder cannot be used.")
    p.add_argument("--host", default="127.0.0.1", help="the address to listen on (default 127.0.0.1: this machine "
                                                       "only; anything else needs --token)")
    p.add_argument("--port", type=int, default=8000, help="the port (default 8000)")
    p.add_argument("--data", type=Path, default=Path("gafd_serve"),
                   help="the folder of the jobs: uploads, results, the job records (default ./gafd_serve)")
    p.add_argument("--jobs", type=_positive_int, default=2, help="jobs run at once, each in its own process (default 2)")
    p.add_argument("--token", help="a secret every request must carry (the printed address holds it); "
                                   "also read from GAFD_SERVE_TOKEN")
    p.add_argument("--job-timeout", type=_positive_float, default=1800.0, metavar="SECONDS",
                   help="a job's time limit (default 1800)")
    p.add_argument("--job-memory", type=_positive_int, default=6000, metavar="MB",
                   help="a job's memory limit (default 6000)")
    p.add_argument("--max-upload-mb", type=_positive_float, default=50.0, help="the largest STEP upload (default 50)")
    p.add_argument("--max-faces", type=_positive_int, help="the most faces a part may have (default: gafd-cad's own "
                                                           "limit)")
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    return p


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def exposure_warning(host: str, token: str | None) -> str:
    """The warning a server open to other machines without a token prints ("" when there is none)."""
    if is_loopback(host) or token:
        return ""
    return (f"gafd-cad serve: warning: listening on {host} with no authentication: anyone who reaches this port "
            f"can upload parts and download every result; pass --token SECRET")


def _check_port(host: str, port: int) -> None:
    if not 0 < port < 65536:
        raise ServeError(f"--port {port} is not a port number; choose one from 1 to 65535")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror:
        raise ServeError(f"--host {host} is not an address of this machine; use 127.0.0.1 or an address "
                         f"`hostname -I` prints") from None
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(addr)
        except OSError as e:
            raise ServeError(f"cannot listen on {host}:{port} ({e.strerror}); choose another --port or stop what "
                             f"uses it") from None


def _check_data(data: Path) -> Path:
    data = data.resolve()
    try:
        (data / "jobs").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ServeError(f"cannot use --data {data} ({e.strerror}); choose a folder you can write") from None
    if not os.access(data, os.W_OK | os.X_OK):
        raise ServeError(f"cannot write in --data {data}; choose a folder you can write")
    return data


def main(argv: list[str]) -> int:
    a = build_serve_parser().parse_args(argv)
    token = a.token or os.environ.get("GAFD_SERVE_TOKEN") or None
    _check_port(a.host, a.port)
    data = _check_data(a.data)
    import uvicorn

    from .app import Settings, create_app
    from .guard import Guard
    from .jobs import Limits

    cores = os.cpu_count() or 1
    cfg = Settings(data=data, workers=a.jobs, token=token, max_upload_mb=a.max_upload_mb, max_faces=a.max_faces,
                   limits=Limits(timeout_s=a.job_timeout, memory_mb=a.job_memory,
                                 workers_per_job=max(1, cores // a.jobs)))
    try:
        app = Guard(create_app(cfg), token, a.max_upload_mb)
    except sqlite3.Error as e:
        raise ServeError(f"cannot open the job records in {data} ({e}); choose another --data") from None
    shown = f"[{a.host}]" if ":" in a.host else a.host
    url = f"http://{shown}:{a.port}/" + (f"?token={token}" if token else "")
    warning = exposure_warning(a.host, token)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    if not a.quiet:
        print(f"gafd-cad serve: {url} (jobs in {data}, {a.jobs} at once; Ctrl-C stops)", file=sys.stderr, flush=True)
    logging.getLogger("gafd_cad.serve").addHandler(logging.StreamHandler(sys.stderr))
    config = uvicorn.Config(app, host=a.host, port=a.port, log_level="warning", access_log=False,
                            timeout_graceful_shutdown=5, lifespan="on")
    try:
        uvicorn.Server(config).run()  # Ctrl-C or SIGTERM: it stops the jobs and returns
    except KeyboardInterrupt:  # uvicorn passes the signal on to gafd-cad's own handler once it has stopped
        pass
    if not a.quiet:
        print(f"gafd-cad serve: stopped; the jobs and their results stay in {data}", file=sys.stderr, flush=True)
    return 0
