"""The process of one batch part: the main command, unchanged, in a process that dies with the
batch worker that started it (``python -m gafd_cad.batch.child PART ... -o DEST``)."""

from __future__ import annotations

import os
import sys

from ..cli import main
from ..options import die_with_parent

if __name__ == "__main__":
    die_with_parent()
    parent = os.environ.get("GAFD_BATCH_PARENT")
    if parent and parent.isdigit() and os.getppid() != int(parent):
        sys.exit(130)  # the worker died before this process could ask to die with it
    sys.exit(main(sys.argv[1:]))
