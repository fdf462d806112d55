"""The ``myodrive`` command line (typer + rich)."""
