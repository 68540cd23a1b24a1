"""Run the command-line interface with ``python -m navtactic``."""

from navtactic.cli import main

main()
