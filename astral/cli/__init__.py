"""The `astral` command line: one module per command, each only calling the library;
`app` holds the group, the shared options and the one error -> exit code mapping."""
from . import compare, figures, optimize, plot, propagate, scan, validate  # noqa: F401  (register)
from .app import main

__all__ = ["main"]

if __name__ == "__main__":  # pragma: no cover
    main()
