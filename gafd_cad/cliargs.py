"""The command line's argument types and the parsers of the sub-commands (``gafd-cad verify``,
``gafd-cad rebuild``); :mod:`.cli` runs them."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from . import __version__
from .errors import UsageError
from .kinds import GraspChoice, Kernel, Method, TorsionModel
from .options import DEFAULT_GRIPPER, DEFAULT_PART_MATERIAL, DEFAULTS


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit code 2
        raise UsageError(f"{message}; see {self.prog} --help")


def _int_at_least(low: int):
    """An argparse type: a whole number >= ``low``."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"expected a number >= {low}, got {v}")
        return v

    return parse


_nonneg_int, _positive_int = _int_at_least(0), _int_at_least(1)


def _number(strict: bool):
    """An argparse type: a number > 0 (strict) or >= 0."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (v > 0 if strict else v >= 0):
            raise argparse.ArgumentTypeError(f"expected a number {'>' if strict else '>='} 0, got {text}")
        return v

    return parse


_positive_float, _nonneg_float = _number(strict=True), _number(strict=False)


def _floats(count: int):
    def parse(text: str) -> tuple:
        try:
            vals = tuple(float(x) for x in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {count} numbers separated by a comma, got {text!r}") from None
        if len(vals) != count or any(v <= 0 for v in vals):
            raise argparse.ArgumentTypeError(f"expected {count} positive numbers separated by a comma, got {text!r}")
        return vals

    return parse


def _pose_error(text: str) -> tuple[float, float]:
    try:
        mm, deg = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected MM,DEG (e.g. 2,5), got {text!r}") from None
    if mm < 0 or deg < 0:
        raise argparse.ArgumentTypeError(f"expected MM,DEG of 0 or more, got {text!r}")
    return mm, deg


def _fraction(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a fraction in [0, 1], got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a fraction in [0, 1] (0.95 for 95 %), got {text}")
    return v


def _verify_arguments(g, D) -> None:
    """The verification options, shared by the design run and ``gafd-cad verify``."""
    g.add_argument("--trials", type=_nonneg_int, default=D["trials"],
                   help=f"picks under pose error after the nominal one (default {D['trials']})")
    g.add_argument("--pose-error", type=_pose_error, metavar="MM,DEG", help="the part's displacement before closing: +-MM "
                   "in the table plane, +-DEG about the approach (default: twice --position-error, 5 deg)")
    g.add_argument("--min-success", type=_fraction, default=D["min_success"],
                   help=f"success rate for the verdict pass (default {D['min_success']:g})")
    g.add_argument("--grip-force", type=_positive_float, metavar="N", help="grip force in the simulation (default: the most "
                   "of the template's minimum, the payload check's and the shake's by hand physics, within the template)")
    g.add_argument("--sim-tips", choices=("auto", "hfield", "cells"), default="auto", help="the fingertips in the simulation: "
                   "height fields, exact convex cells (slower to build, faster to collide), auto (default: cells for V-grooves)")
    g.add_argument("--timestep", type=_positive_float, metavar="MS", help="the simulation's timestep (default 0.5 ms, 0.125 "
                   "for V-grooves; the contacts' time constant is 2 timesteps): finer where the verdict says it matters")
    g.add_argument("--fresh", action="store_true", help="simulate every pick again; by default a pick of the same model, "
                   "settings and pose error run before is taken from the cache folder (MuJoCo runs are deterministic)")


def build_verify_parser() -> argparse.ArgumentParser:
    D = DEFAULTS
    p = _Parser(prog="gafd-cad verify", description="Verify a finished design in simulation (MuJoCo): the nominal "
                "pick and --trials picks under pose error, lifted and shaken; the break-away margins; the verdict.",
                epilog="exit codes: 0 verified (any verdict; 11 with --strict unless pass), 2 bad command line, 3 no "
                       "design in the folder, 5 damaged design files or scene, 8 part too heavy for the gripper, "
                       "9 folder not writable.")
    p.add_argument("out", type=Path, help="the output folder of a gafd-cad design run")
    _verify_arguments(p, D)
    p.add_argument("--seed", type=int, default=D["seed"], help=f"seed of the pose errors (default {D['seed']})")
    p.add_argument("--workers", type=int, default=D["workers"], help="processes for the trials (default 0: all cores)")
    p.add_argument("--mu", type=_nonneg_float, help="simulate with this friction coefficient instead of the design's "
                   "(a study: an oily part; 0 shows what the fingers' shape alone holds, as form closure claims)")
    p.add_argument("--use-scene", action="store_true",
                   help="run the folder's sim/scene.xml as it is (e.g. after editing it) instead of rebuilding it")
    p.add_argument("--strict", action="store_true", help="exit 11 unless the verdict is pass")
    p.add_argument("--json", action="store_true", help="print the verification summary as JSON")
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    p.add_argument("-v", "--verbose", action="store_true", help="log every step")
    return p


def build_rebuild_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gafd-cad rebuild", description="Rebuild the fingers of a params.yaml (edited or not).")
    p.add_argument("params", type=Path, help="params.yaml written by a gafd-cad design run")
    p.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    p.add_argument("--force", action="store_true", help="replace an earlier rebuild in the output folder")
    p.add_argument("--json", action="store_true", help="print the rebuild summary as JSON")
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    p.add_argument("-v", "--verbose", action="store_true", help="log every step")
    return p


EPILOG = """\
examples:
  gafd-cad parts/ping_pong_ball.step                       the seed's ball, default gripper (Robotiq 2F-85)
  gafd-cad parts/emergency_lamp_cap.step --grasp internal  fingers that open inside the cap
  gafd-cad part.step schunk_pgn_plus_p_80 -o fingers/      another gripper of the library, own folder
  gafd-cad part.step auto --rest stable --approach auto    every gripper, the part as it lies, the best side
  gafd-cad bolt.step nut.step --grasp 2:internal           one finger pair for both parts (options per part: N:VALUE)

other commands:
  gafd-cad rebuild params.yaml -o OUT   rebuild the fingers from an edited params.yaml
  gafd-cad verify OUT                   verify a finished design in simulation again (see gafd-cad verify -h)
  gafd-cad batch DIR... -o OUT --jobs 2  a catalogue of parts, one process each (see gafd-cad batch -h)
  gafd-cad serve                        the design flow as a web page on http://127.0.0.1:8000/ (gafd-cad serve -h)

exit codes: 0 ok, 1 internal error (a bug), 2 bad command line, 3 part file unreadable,
4 part not a usable solid, 5 gripper/materials file problem, 6 no force-closure grasp,
7 no clash-free design (several parts: no pair they can share), 8 gripper cannot hold the part, 9 output folder problem, 10 timeout,
11 no design passed the verification (--require-verified), 12 (batch --ray) Ray not installed or not reachable,
13 (serve) the address cannot be listened on or the data folder cannot be used.
See README.md for the outputs."""


def build_parser() -> argparse.ArgumentParser:
    D = DEFAULTS
    p = _Parser(
        prog="gafd-cad",
        description="Design custom fingers for a parallel-jaw gripper from a STEP part (Generic Automated "
                    "Finger Design).",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("inputs", nargs="*", metavar="PART [PART ...] [GRIPPER]",
                   help=f"the workpiece, a STEP file (.step/.stp); several STEP files (or a CSV manifest with columns "
                        f"part, grasp, approach, part_material) get one finger pair for all of them. GRIPPER: a template "
                        f"name (see --list-grippers), a gripper YAML file, or auto: design with every template and keep "
                        f"the first whose design passes (default: {DEFAULT_GRIPPER})")
    p.add_argument("-o", "--out", type=Path, help="output folder (default: ./gafd_out/<part name>/)")
    p.add_argument("--force", action="store_true", help="replace an earlier result in the output folder")
    p.add_argument("--list-grippers", action="store_true", help="print the gripper templates and exit")
    p.add_argument("--list-materials", action="store_true", help="print the materials of materials.yaml and exit")
    g = p.add_argument_group("data arrangement")
    g.add_argument("--solid", type=_positive_int, help="which solid of a multi-solid STEP file (1-based)")
    g.add_argument("--part-material", default=D["part_material"],
                   help=f"workpiece material (default: {DEFAULT_PART_MATERIAL}); see --list-materials")
    g.add_argument("--finger-material", help="finger material (default: the gripper template's)")
    g.add_argument("--mu", type=_nonneg_float, help="override the friction coefficient of the material pair")
    g.add_argument("--deflection", type=_positive_float, metavar="MM",
                   help="mesh deflection in mm (default: 0.2%% of the part's diagonal)")
    g = p.add_argument_group("grasp")
    g.add_argument("--points", type=_positive_int, default=D["points"],
                   help=f"random sample points N (default {D['points']})")
    g.add_argument("--seed", type=int, default=D["seed"], help=f"random seed (default {D['seed']})")
    g.add_argument("--grasp", choices=list(GraspChoice), default=D["grasp"],
                   help="grasp type: external (jaws close on the part), internal (jaws open inside it), "
                        "auto (best of both, default)")
    g.add_argument("--cone-edges", type=_positive_int, default=D["cone_edges"],
                   help=f"friction cone edges m (default {D['cone_edges']})")
    g.add_argument("--torsion-model", choices=list(TorsionModel), default=D["torsion_model"],
                   help=f"contact pressure model for the soft finger's torsion lever (default {D['torsion_model']})")
    g.add_argument("--top", type=_positive_int, default=D["top_k"], help=f"ranked sets to report (default {D['top_k']})")
    g.add_argument("--budget", type=_positive_int, default=D["budget"],
                   help=f"largest number of grasp sets evaluated; more are sampled uniformly (default {D['budget']:.0e})")
    g.add_argument("--kernel", choices=list(Kernel), default=D["kernel"],
                   help="grasp kernel: fast (exact, pruned) or brute (one hull per set, as the seed)")
    g.add_argument("--workers", type=int, default=D["workers"], help="processes for hulls (default 0: all cores)")
    g.add_argument("--grasp-only", action="store_true", help="stop after ranking the grasps (no fingers)")
    d = p.add_argument_group("finger design")
    d.add_argument("--method", choices=list(Method), default=D["method"],
                   help="gafd (default): fingertips at the best grasp set; envelope: blocks minus the whole "
                        "part side, as Velasco and Newman 1998 and SCHUNK eGrip make them")
    d.add_argument("--approach", default=D["approach"],
                   help="the side the gripper comes from: above (default: the file's +Z, or the resting pose's up "
                        "with --rest stable), a direction of the part's frame (+x, -y ... or nx,ny,nz), or auto: "
                        "design from above, and from the four sides with --side-approach, and keep the best")
    d.add_argument("--side-approach", action="store_true",
                   help="with --approach auto, try the four sides too (a part held in a fixture open at the side)")
    d.add_argument("--rest", default=D["rest"], metavar="model|stable[:I]",
                   help="how the part lies on the table: model (default, the file's orientation) or stable[:I], its "
                        "I-th most likely resting pose (1 when I is left out; report.json lists them)")
    d.add_argument("--table-height", type=float, metavar="MM",
                   help="the table plane's position along the approach axis (default: the part's lowest point)")
    d.add_argument("--fixture", action="store_true", help="the part sits in a fixture or nest that keeps it still "
                   "until the fingers close; the verification holds it there (default: free on the table)")
    d.add_argument("--family-sets", type=_positive_int, default=2, metavar="K",
                   help="several parts: each part's best K clash-free designs are combined into a shared pair (default 2)")
    d.add_argument("--family-placement", choices=("auto", "overlaid", "side-by-side"), default="auto",
                   help="several parts: overlaid (their tips share one region of the finger), side-by-side (each part "
                        "its own region along the jaw's width) or auto (default: overlaid, else side by side)")
    d.add_argument("--max-attempts", type=_positive_int, default=D["max_attempts"],
                   help=f"grasp sets tried before giving up ({D['max_attempts']})")
    d.add_argument("--rank", choices=("robust", "epsilon"), default=D["rank"],
                   help="the order the design loop tries the grasp sets: robust (default: epsilon_p10 under "
                        "--pose-error and friction spread, weighed by the torque about the contacts) or epsilon "
                        "(the nominal Ferrari-Canny epsilon, the seed's); Table 1 shows both")
    d.add_argument("--closure", choices=("force", "form", "auto"), default=D["closure"],
                   help="force (default): the tips hold by friction at the contacts; form: they wrap further round the "
                        "part (wider, taller tips, a deeper imprint, towards an enveloping block) until the patches they "
                        "share with it hold it without friction, or the set fails; auto: form where reachable")
    d.add_argument("--robust-sets", type=_positive_int, default=D["robust_sets"], metavar="M",
                   help=f"the best realisable sets by epsilon scored under pose error (default {D['robust_sets']})")
    d.add_argument("--friction-sigma", type=_nonneg_float, default=D["friction_sigma"], metavar="S",
                   help=f"spread of the friction coefficient in that score (default {D['friction_sigma']:g})")
    d.add_argument("--tip-style", choices=("imprint", "vee", "pad"), default="imprint",
                   help="imprint (default): the tip is the part's exact negative at the contact; vee: a V-groove along "
                        "the approach on a contact of a sphere or of a cylinder along the approach, which pushes a part "
                        "that arrives up to --position-error off back to the contact (others keep the imprint); pad: "
                        "a flat pad")
    d.add_argument("--tip-size", type=_floats(2), metavar="W,H",
                   help="fingertip width (across the closing axis) and height (along the approach), mm")
    d.add_argument("--tip-depth", type=_positive_float, metavar="MM",
                   help="how far the tip block reaches past the contact into the part's contour (mm)")
    d.add_argument("--clearance", type=_nonneg_float, default=D["clearance_mm"], metavar="MM",
                   help="offset of the tip's imprint from the part (default 0: the exact contour)")
    d.add_argument("--side-clearance", type=_nonneg_float, default=0.0, metavar="MM",
                   help="more offset across the closing axis, on the imprint's walls along the stroke (default 0)")
    d.add_argument("--position-error", type=_nonneg_float, default=D["position_error_mm"], metavar="MM",
                   help=f"lead-in chamfers let the part self-centre within this error (default {D['position_error_mm']:g} mm)")
    d.add_argument("--section", type=_floats(2), metavar="T,W", help="finger body section thickness, width (mm)")
    d.add_argument("--gap", type=_positive_float, default=D["gap_mm"], metavar="MM",
                   help=f"free space kept around the fingers (default {D['gap_mm']:g} mm)")
    d.add_argument("--obstacle", type=Path, action="append", default=[], metavar="STEP",
                   help="a fixture or neighbouring part (STEP, in the part's frame) the gripper must not touch; "
                        "repeat for several")
    d.add_argument("--safety-factor", type=_positive_float, default=D["safety_factor"],
                   help=f"payload safety factor S (default {D['safety_factor']:g})")
    d.add_argument("--acceleration", type=_nonneg_float, default=D["acceleration_m_s2"], metavar="M_S2",
                   help="robot acceleration for the payload check (m/s2, default 0)")
    v = p.add_argument_group("verification (MuJoCo: pick, lift, hold, shake under pose error)")
    v.add_argument("--no-verify", action="store_true", help="skip the verification stage")
    v.add_argument("--require-verified", action="store_true",
                   help="a design that does not pass the verification is one more failed attempt: try the next set")
    _verify_arguments(v, D)
    o = p.add_argument_group("output")
    o.add_argument("--json", action="store_true", help="print report.json on stdout (no progress bars)")
    o.add_argument("--no-html", action="store_true", help="do not render report.html (saves a few seconds)")
    o.add_argument("--timeout", type=_positive_float, metavar="SECONDS",
                   help="stop cleanly after this many seconds (exit code 10, nothing written)")
    o.add_argument("--progress-file", type=Path, metavar="FILE",
                   help="append the stages and the progress bars to FILE as JSON lines (what gafd-cad serve shows)")
    o.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    o.add_argument("-v", "--verbose", action="store_true", help="log every step (and tracebacks of internal errors)")
    p.add_argument("--version", action="version", version=f"gafd-cad {__version__}")
    return p


def _setup_logging(verbose: bool, quiet: bool, progress_file: Path | None = None) -> None:
    level = logging.INFO if verbose else (logging.ERROR if quiet else logging.WARNING)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("gafd-cad: %(message)s"))
    handler.setLevel(level)
    root = logging.getLogger("gafd_cad")
    root.handlers[:] = [handler, _StageHandler(progress_file)]  # the stages, whatever stderr shows
    root.setLevel(min(level, logging.INFO))
    root.propagate = False


def progress_line(progress_file: Path, **record) -> None:
    """One JSON line appended to ``--progress-file``: ``{"t": unix time, ...record}``."""
    import json
    import time

    with open(progress_file, "a") as f:
        f.write(json.dumps({"t": round(time.time(), 3), **record}) + "\n")


#: the pipeline's INFO lines that open a stage (a --timeout's line names the last one)
STAGE_LINES = ("data arrangement", "verification", "writing the results")


class _StageHandler(logging.Handler):
    """The pipeline's INFO lines: the stage for a --timeout's message, and with --progress-file a
    JSON line each."""

    def __init__(self, path: Path | None):
        super().__init__(logging.INFO)
        self.path = path

    def emit(self, record: logging.LogRecord) -> None:
        if record.levelno != logging.INFO or not record.name.startswith("gafd_cad"):
            return
        text = record.getMessage()
        if text.startswith(STAGE_LINES):
            from .supervise import note_stage

            note_stage(text.split(":", 1)[0] if text.startswith("data arrangement") else text)
        if self.path is not None:
            try:
                progress_line(self.path, stage=text)
            except OSError:
                pass


#: the options a part of a family may set for itself: ``--grasp 2:internal``
PER_PART = {"--grasp": "grasp", "--approach": "approach", "--part-material": "part_material"}
MANIFEST_COLUMNS = {"part", *PER_PART.values()}


def per_part_options(argv: list[str]) -> tuple[list[str], dict[int, dict[str, str]]]:
    """argv without the per-part values (``--grasp N:VALUE``), and those values by part number (1-based)."""
    import re

    rest, per = [], {}
    i = 0
    while i < len(argv):
        tok = argv[i]
        key, eq, val = tok.partition("=")
        if key in PER_PART:
            value, step = (val, 1) if eq else ((argv[i + 1], 2) if i + 1 < len(argv) else ("", 1))
            m = re.fullmatch(r"(\d+):(.+)", value)
            if m:
                if int(m[1]) < 1:
                    raise UsageError(f"{key} {value}: parts are numbered from 1; see gafd-cad --help")
                per.setdefault(int(m[1]), {})[PER_PART[key]] = m[2]
                i += step
                continue
        rest.append(tok)
        i += 1
    return rest, per


def read_manifest(path: Path) -> list[tuple[Path, dict[str, str]]]:
    """A family's CSV manifest: one row a part (column ``part``, optional per-part options)."""
    import csv

    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise UsageError(f"{path}: cannot read the manifest ({e.__class__.__name__}); give a CSV with a part column")
    if not rows or "part" not in (rows[0].keys()):
        raise UsageError(f"{path}: a manifest needs a header with a part column (and optionally "
                         f"{', '.join(sorted(MANIFEST_COLUMNS - {'part'}))})")
    unknown = set(rows[0].keys()) - MANIFEST_COLUMNS
    if unknown:
        raise UsageError(f"{path}: unknown manifest column(s) {', '.join(sorted(unknown))}; the columns are "
                         f"{', '.join(sorted(MANIFEST_COLUMNS))}")
    out = []
    for r in rows:
        part = Path((r.get("part") or "").strip())
        if not part.parts:
            raise UsageError(f"{path}: a row without a part; every row names a STEP file")
        if not part.is_absolute():
            part = Path(path).parent / part
        out.append((part, {k: v.strip() for k, v in r.items() if k != "part" and v and v.strip()}))
    return out


def split_inputs(inputs: list[str]) -> tuple[list[tuple[Path, dict]], str | None]:
    """PART [PART ...] [GRIPPER]: the parts (with a manifest's own options) and the gripper.  The
    first input is always a part; a later one is a part when it is a STEP file or a manifest."""
    parts, grippers = [], []
    for i, item in enumerate(inputs):
        suffix = Path(item).suffix.lower()
        if suffix == ".csv":
            parts += read_manifest(Path(item))
        elif i == 0 or suffix in (".step", ".stp"):
            parts.append((Path(item), {}))
        else:
            grippers.append(item)
    if len(grippers) > 1:
        raise UsageError(f"one gripper for the family, got {', '.join(grippers)}; name the parts as .step/.stp files")
    return parts, grippers[0] if grippers else None
