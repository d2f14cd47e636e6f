"""``gafd-cad verify OUT``: the verification stage on a finished output folder.

The design is read back from the folder (params.yaml, the finger STEP files, the part file it
names); with ``use_scene`` the folder's own ``sim/scene.xml`` is run as it is (a model a user
edited).  The results are written next to the design all or nothing: verification.json, sim/,
the verification section of report.json and of report.html.
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

from ..arrange.plausible import grip_force_warning
from ..errors import ConfigError, InputError, OutputError, PayloadError
from . import outputs
from .inputs import SimInputs, from_folder
from .scene import Scene, SimSettings
from .stage import Verification, VerifyOptions, verify
from .trial import PickSpec

log = logging.getLogger(__name__)


def check_payload(inp: SimInputs) -> None:
    if inp.mass_kg > inp.max_payload_kg:
        raise PayloadError(f"the part weighs {inp.mass_kg:.3g} kg, more than the {inp.max_payload_kg:g} kg payload of "
                           f"the {inp.gripper_name}; choose a larger gripper and design again")


def load_scene(out: Path) -> tuple[Scene, PickSpec, float, SimSettings]:
    """The folder's sim/scene.xml with its meshes and pick.json, checked by MuJoCo."""
    import mujoco

    sim = Path(out) / "sim"
    if not (sim / "scene.xml").is_file() or not (sim / "pick.json").is_file():
        raise InputError(f"{sim} holds no scene.xml and pick.json; run gafd-cad verify {out} without --use-scene first")
    try:
        xml = (sim / "scene.xml").read_text()
        doc = json.loads((sim / "pick.json").read_text())
        spec = PickSpec(**{**doc["spec"], "jaw_range_mm": tuple(doc["spec"]["jaw_range_mm"]),
                           "com_C": tuple(doc["spec"]["com_C"])})
        # the settings as the verify that wrote them resolved them: an older file lacks groove_timestep_s, whose
        # default would put the grooves' timestep on a scene built at its own
        settings = SimSettings(**{"groove_timestep_s": None,
                                  **{k: tuple(v) if isinstance(v, list) else v for k, v in doc["settings"].items()}})
        force = float(doc["grip_force_n"])
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as e:
        raise ConfigError(f"{sim / 'pick.json'} is damaged ({e.__class__.__name__}); run gafd-cad verify {out} "
                          f"without --use-scene to write it again") from None
    assets = {f"meshes/{p.name}": p.read_bytes() for p in sorted((sim / "meshes").glob("*"))} if (sim / "meshes").is_dir() else {}
    sc = Scene(xml, assets, {})
    try:
        sc.model()
    except (ValueError, mujoco.FatalError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else e.__class__.__name__
        raise ConfigError(f"{sim / 'scene.xml'} is not a MuJoCo model MuJoCo can load ({first}); run gafd-cad verify "
                          f"{out} without --use-scene to write it again") from None
    return sc, spec, force, settings


def verify_folder(out: Path, opts: VerifyOptions, use_scene: bool = False, progress=None,
                  geometry_progress=None) -> Verification:
    out = Path(out)
    inp = from_folder(out)
    check_payload(inp)
    scene = load_scene(out) if use_scene else None
    if scene is not None:
        opts = replace(opts, settings=scene[3], grip_force_n=scene[2])
    warnings = []
    if opts.grip_force_n is not None:
        w = grip_force_warning(opts.grip_force_n, inp.grip_force_min_n, inp.grip_force_max_n, inp.gripper_name)
        if w:
            warnings.append(w)
    v = verify(inp, opts, progress, scene=scene[0] if scene else None, geometry_progress=geometry_progress)
    write_into(out, v, v.spec, v.summary["grip_force_n"], warnings)
    for w in warnings:  # once the run is through: a failed run's one line is its error
        log.warning("warning: %s", w)
    return v


def write_into(out: Path, v: Verification, spec: PickSpec, force: float, warnings=()) -> None:
    """verification.json, sim/, report.json's section and report.html's, all or nothing: written
    into a temporary folder inside ``out``, then moved in place, the old files kept aside until
    every new one is in and put back if a move fails; report.json last."""
    out = Path(out)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=".verify-", dir=out))
    except OSError as e:
        raise OutputError(f"cannot write into {out} ({e.strerror}); check its permissions") from None
    aside = tmp / ".old"
    moved: list[str] = []
    asided: list[str] = []
    try:
        outputs.write(tmp, v, spec, force)
        outputs.write_report_section(tmp / "report.json", _read(out / "report.json"), v, warnings)
        if (out / "report.html").is_file():
            page = (out / "report.html").read_text()
            (tmp / "report.html").write_text(outputs.put_section(page, outputs.section(v)))
        aside.mkdir()
        names = sorted((p.name for p in tmp.iterdir() if p.name != ".old"), key=lambda n: n == "report.json")
        for n in names:
            if (out / n).exists():
                (out / n).replace(aside / n)
                asided.append(n)
            (tmp / n).replace(out / n)
            moved.append(n)
    except OSError as e:
        for n in reversed(moved):  # take the new files out, put the old ones back
            try:
                shutil.rmtree(out / n) if (out / n).is_dir() else (out / n).unlink(missing_ok=True)
            except OSError:
                pass
        for n in asided:
            try:
                (aside / n).replace(out / n)
            except OSError:
                pass
        raise OutputError(f"cannot write the verification into {out} ({e.strerror}); check its permissions and "
                          f"free space, then run gafd-cad verify {out} again") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _read(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{path} cannot be read ({e.__class__.__name__}); design the part again") from None
