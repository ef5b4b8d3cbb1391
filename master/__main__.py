"""``python -m master``: see :mod:`master.cli`."""

from master.cli import main

main()
