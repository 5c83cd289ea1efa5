"""``python -m mascot ...`` is ``mascot ...``."""

from mascot.cli import main

raise SystemExit(main())
