"""`python -m astral.cli ...` runs the command line."""
from . import main

main()
