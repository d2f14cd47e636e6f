"""What the resting poses add to the data arrangement: for each part, the arrangement's point
cloud against the stable poses computed on it, in the same process, as a ratio.

    python bench/rest_cost.py [PART.step ...]     (default: the shipped parts)
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    import trimesh  # noqa: F401 - imported once before timing, as a run imports it once

    from gafd_cad.arrange import rest
    from gafd_cad.arrange.load import load_part
    from gafd_cad.arrange.sample import build_cloud

    parts = [Path(a) for a in (argv if argv is not None else sys.argv[1:])] or sorted((ROOT / "parts").glob("*.step"))
    print(f"{'part':40s} {'cloud s':>8s} {'poses s':>8s} {'poses/cloud':>12s} {'poses':>6s}")
    for f in parts:
        part = load_part(f)
        t = time.perf_counter()
        cloud = build_cloud(part, size=10000)
        t_cloud = time.perf_counter() - t
        t = time.perf_counter()
        poses = rest.stable_poses(cloud, part.center_of_mass_mm)
        t_poses = time.perf_counter() - t
        print(f"{f.name:40s} {t_cloud:8.2f} {t_poses:8.2f} {t_poses / t_cloud:12.2f} {len(poses):6d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
