"""``python -m ctgplan.cli``: the same as the ``ctgplan`` command."""

from .app import main

main()
