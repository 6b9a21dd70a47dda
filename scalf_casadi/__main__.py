"""``python -m scalf_casadi`` is the ``scalf`` command line."""

from scalf_casadi.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
