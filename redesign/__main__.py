"""``python -m redesign`` -- the same as the ``redesign`` command."""

from .cli import main

raise SystemExit(main())
