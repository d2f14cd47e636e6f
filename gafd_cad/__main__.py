"""``python -m gafd_cad`` is the ``gafd-cad`` command."""

from .cli import main

raise SystemExit(main())
