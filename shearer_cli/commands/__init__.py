"""Subcommands of the `shearer` CLI, one module each (see shearer_cli.cli)."""
