"""Grasp stage (seed 3.2, 4.2; Fig. 2, middle): contact wrenches (:mod:`.wrench`), force
closure and the Ferrari-Canny epsilon (:mod:`.quality`), the grasp sets (:mod:`.sets`), their
synthesis and ranking (:mod:`.synthesis`, :mod:`.ranking`) and the fast kernel behind it
(:mod:`.closure` filters, :mod:`.bounds`, the process :mod:`.pool`, the best-first
:mod:`.search`).  Pure numpy/scipy: arrays in, arrays out, no shapes, no files.

Hands on a :class:`~.ranking.Synthesis` and :class:`~.ranking.GraspCandidate` records.
"""
