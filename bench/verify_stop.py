"""How fast ``gafd-cad verify`` stops on SIGTERM while its picks run: a copy of a finished
design folder verified afresh (40 picks), SIGTERM 3 s after the simulation's workers start, the
seconds to the exit and the exit code.

    python bench/verify_stop.py OUT          # e.g. the folder of gafd-cad parts/ping_pong_ball.step
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _workers(pid: int) -> set[int]:
    """The children forked from ``pid``: the pool's workers share its command line (the
    resource tracker, started earlier, does not)."""
    try:
        me = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return set()
    out = set()
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                if Path(f"/proc/{d}/stat").read_text().split(") ")[1].split()[1] == str(pid) and \
                        Path(f"/proc/{d}/cmdline").read_bytes() == me:
                    out.add(int(d))
            except (OSError, IndexError):
                pass
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--after", type=float, default=3.0, help="seconds after the workers start")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "v"
        shutil.copytree(args.out, folder)
        p = subprocess.Popen([sys.executable, "-m", "gafd_cad", "verify", str(folder), "--trials", "40", "--fresh",
                              "-q"], stderr=subprocess.PIPE, text=True)
        t0 = time.monotonic()
        while not _workers(p.pid) and p.poll() is None and time.monotonic() - t0 < 600:
            time.sleep(0.2)
        time.sleep(args.after)
        t = time.monotonic()
        p.send_signal(signal.SIGTERM)
        p.wait(600)
        print(f"workers after {t - args.after - t0:.1f} s; SIGTERM to exit {time.monotonic() - t:.1f} s, exit code "
              f"{p.returncode}: {p.stderr.read().strip()[-200:]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
