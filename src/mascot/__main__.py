"""``python -m mascot ...`` is ``mascot ...``."""

from mascot.cli import entry

if __name__ == "__main__":  # not when multiprocessing imports the main module again
    raise SystemExit(entry())
