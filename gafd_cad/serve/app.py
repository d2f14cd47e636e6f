"""The web application of ``gafd-cad serve`` (Starlette): the pages, the JSON API, the live
progress as server-sent events, the downloads.

Routes: ``/`` the upload page, ``/jobs`` the job list, ``/jobs/{id}`` a job's progress and result,
``/jobs/{id}/files/{name}`` a file of its result; ``/api/options``, ``POST /api/jobs``,
``/api/jobs``, ``/api/jobs/{id}``, ``/api/jobs/{id}/events``, ``POST /api/jobs/{id}/cancel``.
A file is served only when its name is one the job's own output folder holds (an exact match
against the folder's listing: a name is never joined onto a path).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response, StreamingResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from .guard import TooLarge, too_large
from .jobs import Limits, Queue
from .store import FINAL, Job, Store, new_id, valid_id

STATIC = Path(__file__).parent / "static"
APPROACHES = ("above", "auto", "+x", "-x", "+y", "-y", "+z", "-z")
RESTS = ("model", "stable", "stable:2", "stable:3")  #: the file's pose, or its 1st to 3rd most likely resting pose
EXTRA_FILES = ("view.glb", "fingers.zip", "run.png")
TYPES = {".step": "application/step", ".stl": "model/stl", ".glb": "model/gltf-binary", ".svg": "image/svg+xml",
         ".yaml": "text/plain; charset=utf-8", ".md": "text/plain; charset=utf-8", ".csv": "text/csv",
         ".xml": "text/plain; charset=utf-8"}


@dataclass(frozen=True)
class Settings:
    data: Path
    workers: int = 2
    token: str | None = None
    limits: Limits = Limits()
    max_upload_mb: float = 50.0
    max_faces: int | None = None
    check_timeout_s: float = 120.0


class BadUpload(Exception):
    def __init__(self, message: str, status: int = 422):
        super().__init__(message)
        self.status = status


def display_name(filename: str | None) -> str:
    """The uploaded file's name for the pages (never a path): its last component, plain characters."""
    name = re.split(r"[\\/]", filename or "")[-1]
    name = re.sub(r"[^A-Za-z0-9._ ()+-]", "_", name).strip(" .") or "part.step"
    return name[:120]


def options() -> dict:
    from ..arrange.gripper import available_grippers, load_gripper
    from ..arrange.materials import load_materials
    from ..kinds import GraspChoice
    from ..options import DEFAULT_GRIPPER, DEFAULT_PART_MATERIAL, DEFAULTS

    grippers = []
    for name in available_grippers():
        g = load_gripper(name)
        grippers.append({"name": name, "title": g.name, "stroke_per_jaw_mm": g.stroke_per_jaw_mm,
                         "grip_force_n": [g.grip_force_min_n, g.grip_force_max_n], "max_payload_kg": g.max_payload_kg,
                         "max_finger_length_mm": g.max_finger_length_mm,
                         "finger_material": g.default_finger_material})
    return {"grippers": grippers, "default_gripper": DEFAULT_GRIPPER, "materials": sorted(load_materials().materials),
            "default_part_material": DEFAULT_PART_MATERIAL, "grasps": [str(g) for g in GraspChoice],
            "approaches": list(APPROACHES), "rests": list(RESTS), "default_trials": DEFAULTS["trials"]}


def settings_from(form, opts: dict) -> dict:
    """The job's settings from the form, each checked against its list of choices."""
    def choice(key, allowed, default):
        v = str(form.get(key) or default)
        if v not in allowed:
            raise BadUpload(f"{key.replace('_', ' ')} {v!r} is not one of {', '.join(map(str, allowed))}", 400)
        return v

    def checked(key, default) -> bool:
        return str(form.get(key, default)).lower() in ("on", "true", "1", "yes")

    names = [g["name"] for g in opts["grippers"]]
    s = {"gripper": choice("gripper", [*names, "upload"], opts["default_gripper"]),
         "part_material": choice("part_material", opts["materials"], opts["default_part_material"]),
         "finger_material": choice("finger_material", ["", *opts["materials"]], ""),
         "grasp": choice("grasp", opts["grasps"], "auto"), "approach": choice("approach", opts["approaches"], "above"),
         "rest": choice("rest", opts["rests"], "model"),
         "fixture": checked("fixture", "off"), "verify": checked("verify", "on")}
    for key, low, high, default in (("trials", 0, 500, opts["default_trials"]), ("solid", 0, 10000, 0)):
        text = str(form.get(key) or default).strip()
        if not text.isdigit() or not low <= int(text) <= high:
            raise BadUpload(f"{key} must be a whole number from {low} to {high}, got {text!r}", 400)
        s[key] = int(text)
    return s


def create_app(cfg: Settings) -> Starlette:
    store = Store(cfg.data)
    jobs = Queue(store, cfg.workers, cfg.limits)
    opts_cache: dict = {}

    def opts() -> dict:
        if not opts_cache:
            opts_cache.update(options())
        return opts_cache

    def page(name: str):
        async def handler(request: Request):
            if "id" in request.path_params and not _job_or_none(request.path_params["id"]):
                return Response("no such job", status_code=404, media_type="text/plain")
            return FileResponse(STATIC / name, media_type="text/html")
        return handler

    def _job_or_none(job_id: str) -> Job | None:
        return store.get(job_id) if valid_id(job_id) else None

    async def api_options(request: Request):
        return JSONResponse({**opts(), "limits": {"max_upload_mb": cfg.max_upload_mb, "max_faces": cfg.max_faces,
                                                  "job_timeout_s": cfg.limits.timeout_s}})

    async def api_create(request: Request):
        job_id = new_id()
        folder = store.folder(job_id)
        try:
            async with request.form(max_files=2, max_fields=20) as form:
                s = settings_from(form, opts())
                part = form.get("part")
                if part is None or not hasattr(part, "read"):
                    raise BadUpload("choose a STEP file of the part to upload", 400)
                folder.mkdir(parents=True)
                await _save(part, folder / "part.step", cfg.max_upload_mb)
                gripper_file = None
                if s["gripper"] == "upload":
                    g = form.get("gripper_file")
                    if g is None or not hasattr(g, "read"):
                        raise BadUpload("choose the gripper's YAML file, or one of the library's grippers", 400)
                    gripper_file = folder / "gripper.yaml"
                    await _save(g, gripper_file, 1.0)
                name = display_name(part.filename)
            result = await asyncio.to_thread(_check, folder, gripper_file, cfg, s["solid"])
            if not result.get("ok"):
                msg = result.get("message", "the part could not be read")
                for a, b in ((str(folder / "part.step"), name), (str(folder / "gripper.yaml"), "the gripper file"),
                             ("part.step", name), ("gripper.yaml", "the gripper file")):
                    msg = msg.replace(a, b)
                raise BadUpload(msg.replace("with --solid N", "in the solid field").replace("--solid ", "solid "))
        except BadUpload as e:
            shutil.rmtree(folder, ignore_errors=True)
            return JSONResponse({"error": str(e)}, status_code=e.status)
        except TooLarge:  # the body, counted as it came, passed the limit (a stream without a length)
            shutil.rmtree(folder, ignore_errors=True)
            return JSONResponse({"error": too_large(cfg.max_upload_mb)}, status_code=413, headers={"Connection": "close"})
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        job = Job(job_id, time.time(), name, {**s, "check": result})
        jobs.submit(job)
        return JSONResponse({"id": job_id, "url": f"/jobs/{job_id}"}, status_code=201)

    async def api_list(request: Request):
        return JSONResponse({"jobs": [j.to_dict() for j in store.all()]})

    def job_state(job: Job) -> dict:
        d = job.to_dict()
        d["position"] = jobs.position(job.id) if job.state == "queued" else None
        folder = store.folder(job.id)
        d["progress"] = _progress(folder / "progress.jsonl", {str(folder / "part.step"): job.part_name,
                                                              str(folder / "gripper.yaml"): "the gripper file",
                                                              str(folder): "the job"}, job.started)
        if job.state == "done":
            d["files"] = _files(store.folder(job.id))
        elif (store.folder(job.id) / "run.png").is_file():
            d["files"] = ["run.png"]
        return d

    async def api_job(request: Request):
        job = _job_or_none(request.path_params["id"])
        if job is None:
            return JSONResponse({"error": "no such job"}, status_code=404)
        return JSONResponse(job_state(job))

    async def api_events(request: Request):
        job_id = request.path_params["id"]
        if _job_or_none(job_id) is None:
            return JSONResponse({"error": "no such job"}, status_code=404)

        async def stream():
            last = None
            while True:
                job = store.get(job_id)
                state = job_state(job)
                text = json.dumps(state)
                if text != last:
                    last = text
                    yield f"data: {text}\n\n"
                if job.state in FINAL or await request.is_disconnected():
                    return
                await asyncio.sleep(0.5)

        return StreamingResponse(stream(), media_type="text/event-stream", headers={"Cache-Control": "no-store"})

    async def api_cancel(request: Request):
        job_id = request.path_params["id"]
        if _job_or_none(job_id) is None:
            return JSONResponse({"error": "no such job"}, status_code=404)
        if not jobs.cancel(job_id):
            return JSONResponse({"error": "the job has already finished"}, status_code=409)
        return JSONResponse({"id": job_id, "cancelled": True})

    async def job_file(request: Request):
        job = _job_or_none(request.path_params["id"])
        if job is None:
            return Response("no such job", status_code=404, media_type="text/plain")
        folder = store.folder(job.id)
        name = request.path_params["name"]
        listing = _files(folder) if job.state == "done" else [f for f in ("run.png",) if (folder / f).is_file()]
        if name not in listing:  # an exact name of the job's own listing, or nothing
            return Response("no such file in this job's result", status_code=404, media_type="text/plain")
        path = folder / name if name in EXTRA_FILES else folder / "out" / name
        download = name.endswith((".step", ".stl", ".zip", ".yaml"))
        stem = Path(job.part_name).stem
        filename = f"{stem}_{Path(name).name}" if download else None
        return FileResponse(path, media_type=TYPES.get(path.suffix), filename=filename,
                            content_disposition_type="attachment" if download else "inline")

    @contextlib.asynccontextmanager
    async def lifespan(app):
        jobs.start()
        try:
            yield
        finally:
            await asyncio.to_thread(jobs.stop)
            store.close()

    routes = [Route("/", page("index.html")), Route("/jobs", page("jobs.html")),
              Route("/jobs/{id}", page("job.html")), Route("/jobs/{id}/files/{name:path}", job_file),
              Route("/api/options", api_options), Route("/api/jobs", api_create, methods=["POST"]),
              Route("/api/jobs", api_list), Route("/api/jobs/{id}", api_job),
              Route("/api/jobs/{id}/events", api_events), Route("/api/jobs/{id}/cancel", api_cancel, methods=["POST"]),
              Mount("/static", StaticFiles(directory=STATIC), name="static")]
    app = Starlette(routes=routes, lifespan=lifespan)
    app.state.store, app.state.jobs = store, jobs
    return app


async def _save(upload, path: Path, limit_mb: float) -> None:
    size = 0
    with open(path, "wb") as f:
        while chunk := await upload.read(1 << 20):
            size += len(chunk)
            if size > limit_mb * 1e6:
                raise BadUpload(f"{display_name(upload.filename)}: {too_large(limit_mb)}", 413)
            f.write(chunk)


def _check(folder: Path, gripper: Path | None, cfg: Settings, solid: int = 0) -> dict:
    """The upload checked in a process of its own (a file that hangs or crashes the reader)."""
    cmd = [sys.executable, "-m", "gafd_cad.serve.check", str(folder / "part.step")]
    if solid:
        cmd += ["--solid", str(solid)]
    if gripper is not None:
        cmd += ["--gripper", str(gripper)]
    if cfg.max_faces:
        cmd += ["--max-faces", str(cfg.max_faces)]
    try:
        r = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True, cwd=folder,
                           timeout=cfg.check_timeout_s, start_new_session=True)
    except subprocess.TimeoutExpired:
        return {"ok": False, "message": f"reading the part took over {cfg.check_timeout_s:g} s; simplify it or run "
                                        f"gafd-cad on it directly"}
    try:
        return json.loads(r.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return {"ok": False, "message": "the part could not be read: the reader crashed on it (a damaged file?); "
                                        "export it again as STEP AP214 or AP242"}


def _progress(path: Path, replace: dict[str, str], started: float | None) -> dict:
    """The stages so far (each with its second from the start; the server's paths replaced by
    what the user knows) and the last bar of a job's progress file."""
    out: dict = {"stage": "", "stages": [], "label": "", "done": 0, "total": 0}
    try:
        lines = path.read_text().splitlines()[-400:]
    except OSError:
        return out
    for ln in lines:
        try:
            rec = json.loads(ln)
        except ValueError:
            continue
        if "stage" in rec:
            text = rec["stage"]
            for a, b in replace.items():
                text = text.replace(a, b)
            out["stage"] = text
            out["stages"].append([round(rec["t"] - started, 1) if started else None, text])
        elif "label" in rec:
            out.update(label=rec["label"], done=rec["done"], total=rec["total"])
    return out


def _files(folder: Path) -> list[str]:
    """The names a job's result offers: its output folder's files and the server's extras."""
    out = folder / "out"
    names = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) if out.is_dir() else []
    return names + [n for n in EXTRA_FILES if (folder / n).is_file()]
