"""The batch on Ray: one task per part (``num_cpus=1`` and the part's memory request), each running
the same :func:`.worker.run` as the local pool, results taken as they finish.

``--ray local`` starts a Ray instance on this machine bound to 127.0.0.1 (no dashboard, no usage
reporting) and stops it at the end; ``--ray ADDRESS`` joins a running cluster.  A task on the
driver's own node reads the part and writes the part's folder in place; a task on another node
gets the files' bytes, runs in a temporary folder there and sends the folder back as a tar archive,
so a cluster needs no shared file system.  A Ray worker killed mid-task is retried once
(``max_retries=1``) and then recorded as ``worker-lost``.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import tarfile
import tempfile
from dataclasses import replace
from pathlib import Path

from ..errors import ClusterError
from . import worker


def run_shipped(task: worker.Task, files: dict[int, tuple[str, bytes]], slot: str):
    """Run ``task`` on a node without the driver's files: the arguments at the indices of
    ``files`` are written to a temporary folder first.  Returns the outcome, the part's folder as
    a tar archive (empty without one) and the log."""
    with tempfile.TemporaryDirectory(prefix="gafd-batch-") as d:
        argv = list(task.argv)
        for i, (name, data) in files.items():
            p = Path(d) / "in" / str(i) / Path(name).name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
            argv[i] = str(p)
        dest, log = Path(d) / "out" / task.name, Path(d) / "run.log"
        o = worker.run(replace(task, argv=tuple(argv)), dest, log, slot)
        buf = io.BytesIO()
        if dest.is_dir():
            with tarfile.open(fileobj=buf, mode="w:gz") as tar:
                tar.add(dest, arcname=task.name)
        return o, buf.getvalue(), log.read_bytes() if log.is_file() else b""


def unpack(out: Path, name: str, archive: bytes, log_bytes: bytes) -> None:
    """A shipped part's folder and log into OUT (a folder of the same name replaced)."""
    (out / "logs").mkdir(parents=True, exist_ok=True)
    (out / "logs" / f"{name}.log").write_bytes(log_bytes)
    if not archive:
        return
    staging = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=out))
    try:
        with tarfile.open(fileobj=io.BytesIO(archive), mode="r:gz") as tar:
            tar.extractall(staging, filter="data")  # no path leaves the staging folder
        dest = out / name
        if dest.exists():
            shutil.rmtree(dest)
        os.replace(staging / name, dest)
        rep = dest / "report.json"
        if rep.is_file():  # the folder's own place, not the worker's temporary one
            data = json.loads(rep.read_text())
            data["output"] = str(dest.resolve())
            rep.write_text(json.dumps(data, indent=2))
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _body(task: worker.Task, driver_node: str, out: str, files: dict):
    import ray

    ctx = ray.get_runtime_context()
    slot = f"ray-{ctx.get_node_id()[:8]}-{os.getpid()}"
    if ctx.get_node_id() == driver_node:
        tries = Path(out) / ".gafd-batch" / "tries" / task.name
        tries.parent.mkdir(parents=True, exist_ok=True)
        with open(tries, "a") as f:
            f.write("x")
        o = worker.run(task, Path(out) / task.name, Path(out) / "logs" / f"{task.name}.log", slot)
        return o, None, None
    return run_shipped(task, files, slot)


def loopback(address: str) -> bool:
    host = address.rsplit(":", 1)[0].strip("[]")
    return address == "local" or host in ("127.0.0.1", "localhost", "::1")


def _reachable(address: str, seconds: float = 5.0) -> str:
    """Why the cluster's GCS port cannot be reached, or "" (Ray itself retries for minutes)."""
    import socket

    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        return "expected the head node's address as host:port (e.g. 10.0.0.5:6379)"
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=seconds):
            return ""
    except OSError as e:
        return f"nothing answers at {address} ({e.strerror or e.__class__.__name__})"


def connect(address: str, jobs: int):
    """Ray, started (``local``) or joined; a one-line ClusterError when it cannot be."""
    if loopback(address):
        # Ray rewrites a node address of 127.0.0.1 to the machine's own and listens on every
        # interface, unless it runs local-only as on macOS: then every server binds 127.0.0.1
        os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    try:
        import ray
    except ImportError:
        raise ClusterError("Ray is not installed; install it with pip install 'gafd-cad[ray]', or run the batch "
                           "without --ray") from None
    if address != "local":
        why = _reachable(address)
        if why:
            raise ClusterError(f"could not join the Ray cluster at {address}: {why}; start it with ray start --head "
                               f"or check the address (ray status on the head node)")
    kw = dict(include_dashboard=False, log_to_driver=False, configure_logging=False, ignore_reinit_error=True)
    try:
        if address == "local":
            ray.init(num_cpus=jobs, _node_ip_address="127.0.0.1", **kw)
        elif loopback(address):
            ray.init(address=address, _node_ip_address="127.0.0.1", **kw)
        else:
            ray.init(address=address, **kw)
    except Exception as e:  # noqa: BLE001 - Ray raises ConnectionError, RuntimeError, ValueError...
        what = "start a local Ray instance" if address == "local" else f"join the Ray cluster at {address}"
        raise ClusterError(f"could not {what}: {e.__class__.__name__}: {str(e).splitlines()[0] if str(e) else ''}; "
                           f"check the address (ray status) or run without --ray") from None
    return ray


def run(ray, todo, s, done, finish) -> None:
    """Every planned part as a Ray task; ``done(finish(...))``, the record, as each finishes.  Ray
    is shut down at the end (with ``--ray local`` that stops the instance it started)."""
    try:
        remote = ray.remote(_body).options(num_cpus=1, max_retries=1, retry_exceptions=False,
                                           memory=int((s.memory_mb or 2048) * 2**20))
        driver = ray.get_runtime_context().get_node_id()
        # as many tasks in flight as the cluster has cores, the next submitted as one finishes: the
        # parts' bytes go into the object store as their tasks start, not the whole catalogue at once
        window = max(1, int(ray.cluster_resources().get("CPU", 1)))
        queue, refs = list(todo), {}

        def submit():
            while queue and len(refs) < window:
                p = queue.pop(0)
                files = {0: (p.job.path.name, _read(p.job.path))}
                g = p.task.argv[1] if len(p.task.argv) > 1 and Path(p.task.argv[1]).suffix.lower() in (".yaml", ".yml") \
                    else None
                if g and Path(g).is_file():
                    files[1] = (Path(g).name, Path(g).read_bytes())
                tries = s.out / ".gafd-batch" / "tries" / p.job.name
                tries.unlink(missing_ok=True)
                refs[remote.remote(p.task, driver, str(s.out.resolve()), ray.put(files))] = p

        submit()
        try:
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1)
                for ref in ready:
                    p = refs.pop(ref)
                    done(_record(ray, ref, p, s, finish))
                submit()
        except KeyboardInterrupt:
            for ref in refs:
                ray.cancel(ref, force=True)
            raise
    finally:
        ray.shutdown()


def _read(p: Path) -> bytes:
    try:
        return p.read_bytes()
    except OSError:
        return b""  # the part's run reports the unreadable file on its row


def _record(ray, ref, p, s, finish):
    tries_file = s.out / ".gafd-batch" / "tries" / p.job.name
    tries = max(1, len(tries_file.read_text())) if tries_file.is_file() else 1
    try:
        o, archive, log_bytes = ray.get(ref)
    except ray.exceptions.RayError as e:
        rec = finish(s, p, worker.Outcome(None, "", 0.0, 0.0, "ray", ""), tries=2)
        rec.status = "worker-lost"
        rec.reason = (f"the Ray worker running it died twice (retried once): {e.__class__.__name__}; see the Ray "
                      f"logs of the node")
        return rec
    if archive is not None:
        unpack(s.out, p.job.name, archive, log_bytes)
    return finish(s, p, o, tries=tries)
