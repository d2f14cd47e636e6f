"""Virtual experimental verification (the seed's last key process, Fig. 1): every design picked,
lifted and shaken in MuJoCo under pose error, its physics checked against hand calculations.

:mod:`.inputs` gathers what a design hands on (from the run or from an output folder),
:mod:`.pieces` turns the solids into collision geometry with a measured error, :mod:`.scene`
writes the MuJoCo model, :mod:`.trial` runs one pick (and the break-away ramps), and
:mod:`.stage` runs them all and gives the verdict.  Hands on a :class:`~.stage.Verification`.
"""

import os

# MuJoCo picks its OpenGL back end when it is first imported: off-screen, headless
os.environ.setdefault("MUJOCO_GL", "egl")
