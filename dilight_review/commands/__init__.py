"""The `dilight` subcommands, one module each; cli.py registers them."""
