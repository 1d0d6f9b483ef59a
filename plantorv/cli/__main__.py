"""``python -m plantorv.cli`` = the ``plantorv`` command."""

from plantorv.cli.app import main

main()
