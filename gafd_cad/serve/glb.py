"""The web page's 3D model: ``assembly.step`` (workpiece, fingers, jaws, housing at the grasp pose)
tessellated by OpenCascade and written as one binary glTF (``view.glb``, metres, y up as glTF
wants it: the assembly's z is the file's y; each component a named node with the assembly's
colour).

``python -m gafd_cad.serve.glb OUT_FOLDER VIEW.glb`` runs it in a process of its own (the job's
worker runs it after the design, with a timeout, like every heavy step of a job).
"""

from __future__ import annotations

import sys
from pathlib import Path

#: the components, in the assembly's order, with the colours of the STEP, the pictures and the page
COMPONENTS = ("workpiece", "finger_1", "finger_2", "jaw_1", "jaw_2", "housing")


def colour_of(name: str) -> tuple[float, float, float]:
    from ..output.export import FINGER_RGB, HOUSING_RGB, JAW_RGB, PART_RGB

    if name.startswith("finger_"):
        return FINGER_RGB.get(int(name.rsplit("_", 1)[1]), FINGER_RGB[1])
    return {"workpiece": PART_RGB, "housing": HOUSING_RGB}.get(name, JAW_RGB)


def write_glb(out_folder: Path, glb: Path) -> dict:
    """``view.glb`` from the output folder's assembly; returns ``{name: triangles}``."""
    import numpy as np
    import trimesh

    from ..occ import mesh, step, topo

    comps = step.read_step_names(Path(out_folder) / "assembly.step")
    if not comps:
        raise ValueError("assembly.step holds no components")
    size = max(float(np.ptp(topo.bbox(shape), axis=0).max()) for _, shape in comps)
    scene = trimesh.Scene()
    counts = {}
    for name, shape in comps:
        V, F = mesh.shape_mesh(shape, max(0.02, size * 1e-3))
        rgb = colour_of(name)
        V = np.asarray(V) / 1000.0
        m = trimesh.Trimesh(np.column_stack([V[:, 0], V[:, 2], -V[:, 1]]), np.asarray(F), process=False)
        m.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(
            name=name, baseColorFactor=[*rgb, 1.0], metallicFactor=0.05, roughnessFactor=0.65))
        scene.add_geometry(m, node_name=name, geom_name=name)
        counts[name] = int(len(F))
    glb = Path(glb)
    tmp = glb.with_name(glb.name + ".tmp")
    tmp.write_bytes(scene.export(file_type="glb"))
    tmp.replace(glb)
    return counts


if __name__ == "__main__":
    counts = write_glb(Path(sys.argv[1]), Path(sys.argv[2]))
    print(" ".join(f"{k}={v}" for k, v in counts.items()))
