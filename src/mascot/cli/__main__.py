"""``python -m mascot.cli ...`` is ``mascot ...``."""

from mascot.cli import main

raise SystemExit(main())
