"""``python -m factory``: the ``factory`` command (see :mod:`factory.cli`)."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
