"""The command line's argument types and the parsers of the sub-commands (``gafd-cad verify``,
``gafd-cad rebuild``); :mod:`.cli` runs them."""

from __future__ import annotations

import argparse
from pathlib import Path

from .errors import UsageError
from .options import DEFAULTS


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


_nonneg_int = _int_at_least(0)
_positive_int = _int_at_least(1)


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


_positive_float = _number(strict=True)
_nonneg_float = _number(strict=False)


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
    g.add_argument("--pose-error", type=_pose_error, metavar="MM,DEG",
                   help="the part's displacement before closing: +-MM in the table plane, +-DEG about the approach "
                        "(default: twice --position-error, 5 deg)")
    g.add_argument("--min-success", type=_fraction, default=D["min_success"],
                   help=f"success rate for the verdict pass (default {D['min_success']:g})")
    g.add_argument("--grip-force", type=_positive_float, metavar="N",
                   help="grip force in the simulation (default: the template's minimum, or the payload check's if more)")
    g.add_argument("--fresh", action="store_true",
                   help="simulate every pick again; by default a pick of the same model, settings and pose error "
                        "run before is taken from the cache folder (MuJoCo runs are deterministic)")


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
