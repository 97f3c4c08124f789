"""One module per ``cerlp-vln`` subcommand: ``register(subparsers)`` adds it."""
