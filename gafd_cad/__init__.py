"""gafd-cad: Generic Automated Finger Design for parallel-jaw grippers, on OpenCascade.

Stages, in the order the data flows (seed Fig. 2):

``load``      STEP -> healed solid (mm), mass properties            (data arrangement)
``sample``    solid -> point cloud with exact outward normals       (data arrangement)
``contact``   materials -> mu, contact model, minimum contacts      (data arrangement)
``grasp``     points -> force-closure sets ranked by epsilon        (grasp)
``design``    best set -> fingertips, bodies, clash check, retry    (finger design)
``export``    STEP / STL / YAML / reports                           (output)

:func:`gafd_cad.pipeline.run` is the one orchestrator the CLI, the FreeCAD macro's
subprocess and the tests go through.
"""

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())
