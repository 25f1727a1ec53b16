"""`python -m revi.cli`, as the tests and the demo run the command."""

from revi.cli import main

main()
