"""Subcommands of the ``robonova`` CLI, one module per command (``robonova.cli.COMMANDS``);
``args`` holds the flags several commands share."""
