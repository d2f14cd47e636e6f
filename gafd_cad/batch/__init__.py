"""``gafd-cad batch``: a catalogue of parts, each designed by the main command in its own process,
on this machine's cores (:mod:`.pool`) or on a Ray cluster (:mod:`.rayrun`).

The unit of work is one part in one process (OpenCascade is not thread-safe): :mod:`.worker` runs
``python -m gafd_cad PART ...`` with a timeout and a memory limit and turns every way it ends into
a :class:`~.records.PartRecord`; :mod:`.inputs` finds the parts and their options, :mod:`.records`
keeps the records, the resume hashes, ``summary.csv`` and ``index.html``.
"""
