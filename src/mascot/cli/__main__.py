"""``python -m mascot.cli ...`` is ``mascot ...``."""

from mascot.cli import entry

raise SystemExit(entry())
