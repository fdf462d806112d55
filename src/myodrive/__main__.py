"""``python -m myodrive``: the command line."""

from myodrive.cli.main import run

run()
