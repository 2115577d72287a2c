"""``python -m ctgplan.cli``: the same as the ``ctgplan`` command."""

from .app import main

if __name__ == "__main__":      # batch workers import the main module again: never re-run it
    main()
