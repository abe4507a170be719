"""`python -m nnsmc.cli`: the command line."""

from . import main

main()
