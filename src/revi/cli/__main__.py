"""`python -m revi.cli`, as the tests and the demo run the command."""

from revi.cli import main

# Guarded: a process spawned by the command (the server's pricer) imports this module
# again as __mp_main__, and must not run the command a second time.
if __name__ == "__main__":
    main()
