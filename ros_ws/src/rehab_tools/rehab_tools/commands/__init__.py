"""The rehab CLI's subcommands: one module each, with `register(subparsers)`.

A new command is a new module here; `rehab_tools.cli` finds it.
"""
