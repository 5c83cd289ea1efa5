"""``python -m mascot.runtime ...`` is ``mascot ...`` (how ``mascot launch`` starts its
processes, with the same interpreter)."""

from mascot.cli import main

if __name__ == "__main__":  # not when multiprocessing imports the main module again
    raise SystemExit(main())
