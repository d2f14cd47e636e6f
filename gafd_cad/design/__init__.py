"""Finger design stage (seed 3.3, 4.3; Fig. 2, bottom): is the grasp set realisable by the
gripper (:mod:`.pose`), where do the fingers go (:mod:`.layout`, with :mod:`.clip` and
:mod:`.jaws`), the solids (:mod:`.finger`), the clash check (:mod:`.clash`) and the loop that
takes the next set on a failure (:mod:`.loop`); the enveloping method (:mod:`.envelope`), the
payload check (:mod:`.payload`) and the metrics of a design (:mod:`.metrics`).

Hands on a :class:`~.loop.Design`.
"""
