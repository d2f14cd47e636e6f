"""``gafd-cad batch INPUT... [GRIPPER] -o OUT [--jobs N] [--ray local|ADDRESS] [--timeout-per-part S]
[--memory-per-part MB] [--resume]`` plus every per-part option of the main command.

The per-part options are told apart from the inputs by the main command's own option table, and
checked by its parser before anything runs, so a misspelt option is one line and exit 2 at once.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..cliargs import _int_at_least, _Parser, _positive_float, _positive_int, _setup_logging
from ..errors import OutputError, UsageError
from .inputs import is_step

#: options of the main command a batch sets itself
OWNED = {"-o": "-o OUT is the batch's folder", "--out": "-o OUT is the batch's folder",
         "--json": "the batch writes summary.csv", "--timeout": "use --timeout-per-part",
         "--list-grippers": "run gafd-cad --list-grippers", "--list-materials": "run gafd-cad --list-materials",
         "--force": "a batch always replaces its parts' folders", "--version": "run gafd-cad --version"}

EPILOG = """\
INPUT: folders (searched for .step/.stp), STEP files, or a CSV manifest (columns: part, and any of gripper,
grasp, approach, part_material, points, rest, fixture (yes/no); paths relative to the manifest). GRIPPER: a template name or a .yaml
file, for every part without its own. Every option of gafd-cad PART (--points, --no-verify, --trials ...)
applies to each part.

outputs: OUT/<part>/ as gafd-cad writes it, OUT/summary.csv, OUT/index.html, OUT/logs/<part>.log.
exit codes: 0 every part ran (parts without a design are rows of summary.csv), 2 bad command line or
manifest, 3 an input is missing or holds no STEP file, 9 OUT not writable, 12 Ray not installed or not
reachable, 130 interrupted (finished parts stay)."""


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gafd-cad batch", description="Design fingers for a catalogue of parts, each part in its own "
                "process, on this machine's cores or a Ray cluster.", epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("inputs", nargs="+", help="folders, STEP files or a CSV manifest; then optionally the gripper")
    p.add_argument("-o", "--out", type=Path, required=True, help="the batch's output folder")
    p.add_argument("--jobs", type=_positive_int, default=1, help="parts run at once (default 1; one core each)")
    p.add_argument("--ray", metavar="local|ADDRESS",
                   help="run the parts as Ray tasks: local starts a Ray instance on 127.0.0.1, ADDRESS joins a cluster "
                        "(host:port); needs pip install 'gafd-cad[ray]'")
    p.add_argument("--timeout-per-part", type=_positive_float, metavar="S",
                   help="a part still running after S seconds is stopped and recorded as timeout")
    p.add_argument("--memory-per-part", type=_int_at_least(64), default=6144, metavar="MB",
                   help="a part whose processes use more memory is stopped and recorded as out-of-memory "
                        "(default 6144)")
    p.add_argument("--resume", action="store_true",
                   help="skip parts already done with the same inputs (part and gripper files, options, version)")
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    p.add_argument("-v", "--verbose", action="store_true", help="log each part as it finishes")
    return p


def _main_options():
    """The main command's optional arguments: option string -> number of values it takes."""
    from ..cliargs import build_parser as main_parser

    table = {}
    for a in main_parser()._actions:
        for s in a.option_strings:
            table[s] = 0 if a.nargs == 0 else 1
    return table


FLAGS = {"--resume", "-q", "--quiet", "-v", "--verbose"}


def split(argv: list[str]) -> tuple[list[str], list[str]]:
    """The batch's own arguments and the per-part options of the main command."""
    batch_own = {s for a in build_parser()._actions for s in a.option_strings}
    per_part = _main_options()
    own, common = [], []
    i = 0
    while i < len(argv):
        tok = argv[i]
        key = tok.split("=", 1)[0]
        if tok == "--":
            own += argv[i:]
            break
        if tok in ("-h", "--help") or not tok.startswith("-"):
            own.append(tok)
        elif key in batch_own:
            own.append(tok)
            if key not in FLAGS and "=" not in tok:
                own += argv[i + 1:i + 2]
                i += 1
        elif key in OWNED:
            raise UsageError(f"{key} is not a batch option: {OWNED[key]}; see gafd-cad batch --help")
        elif key in per_part:
            common.append(tok)
            if per_part[key] and "=" not in tok:
                common += argv[i + 1:i + 2]
                i += 1
        else:
            raise UsageError(f"unrecognized argument: {tok}; see gafd-cad batch --help")
        i += 1
    return own, common


def _gripper_arg(inputs: list[str]) -> tuple[list[str], str | None]:
    """INPUT... [GRIPPER]: the last positional is the gripper when it is a template name or a
    .yaml file (not a folder, a STEP file or a manifest)."""
    if len(inputs) < 2:
        return inputs, None
    last = inputs[-1]
    p = Path(last)
    if p.suffix.lower() in (".yaml", ".yml"):
        return inputs[:-1], last
    if p.is_dir() or is_step(p) or p.suffix.lower() == ".csv" or p.exists():
        return inputs, None
    return inputs[:-1], last


def main(argv: list[str]) -> int:
    own, common = split(argv)
    args = build_parser().parse_args(own)
    inputs, gripper = _gripper_arg(args.inputs)
    from ..cliargs import build_parser as main_parser

    _setup_logging(args.verbose, args.quiet)
    main_parser().parse_intermixed_args(["part.step", *([gripper] if gripper else []), *common])  # exit 2 at once
    if gripper:
        from ..arrange.gripper import resolve_gripper_path

        g = resolve_gripper_path(gripper)  # an unknown template: exit 5 at once
        if not g.is_file():
            from ..errors import ConfigError

            raise ConfigError(f"the gripper file {g} does not exist; give a template name (gafd-cad --list-grippers) "
                              f"or a gripper YAML")
    if not any(c == "--workers" or c.startswith("--workers=") for c in common):
        common += ["--workers", "1"]  # one core a part: --jobs parts share the machine
    from .inputs import collect
    from .run import BatchSettings, execute

    jobs = collect(inputs)
    ray = None
    if args.ray:
        from .rayrun import connect

        ray = connect(args.ray, args.jobs)  # before anything is written
    out = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".gafd-batch-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise OutputError(f"cannot write to the batch folder {out}: {e.strerror or e}; choose another -o") from None
    s = BatchSettings(out=out, jobs=args.jobs, timeout_s=args.timeout_per_part, memory_mb=args.memory_per_part,
                      resume=args.resume, ray=args.ray, common=tuple(common), gripper=gripper)
    show = not args.quiet and sys.stderr.isatty()
    try:
        recs, seconds, skipped = execute(jobs, s, show, ray)
    except KeyboardInterrupt:
        from .records import load

        kept = sum(1 for j in jobs if (r := load(out, j.name)) is not None and r.status != "interrupted")
        print(f"gafd-cad: batch interrupted; the {kept} part(s) done are in {out} (summary.csv); run the same command "
              f"with --resume to go on", file=sys.stderr)
        return 130
    if not args.quiet:
        from collections import Counter

        counts = Counter(r.status for r in recs)
        print(f"{len(recs)} parts in {seconds:.1f} s: " + ", ".join(f"{n} {k}" for k, n in counts.most_common())
              + (f" ({skipped} done before, skipped by --resume)" if skipped else ""))
        print(f"summary   {(out / 'summary.csv').resolve()}")
        print(f"index     {(out / 'index.html').resolve()}")
    return 0
