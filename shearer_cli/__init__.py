"""shearer_cli: the `shearer` command line, the top layer (see docs/architecture.md)."""
