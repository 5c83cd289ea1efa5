"""``python -m mascot ...`` is ``mascot ...``."""

from mascot.cli import main

if __name__ == "__main__":  # not when multiprocessing imports the main module again
    raise SystemExit(main())
