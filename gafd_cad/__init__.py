"""gafd-cad: Generic Automated Finger Design for parallel-jaw grippers, on OpenCascade.

Stages, one package each, in the order the data flows (seed Fig. 2):

``arrange``   STEP -> healed solid (mm), point cloud with exact normals; materials -> mu,
              contact model, minimum contacts; gripper template        -> Arrangement
``grasp``     points -> force-closure sets ranked by epsilon           -> Synthesis, GraspCandidate
``design``    best realisable set -> fingertips, bodies, clash check, retry  -> Design
``output``    STEP / STL / params.yaml / clash report / report.json / report.html

No stage imports a later one; only ``occ`` imports OpenCascade.

:func:`gafd_cad.pipeline.run` is the one orchestrator the CLI, the FreeCAD macro's
subprocess and the tests go through.
"""

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())
