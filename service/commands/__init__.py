"""Sub-commands of the ``qsam`` command line, one module each (as ``tablegen.commands``).

Every module in this package defines ``register(subparsers)``, which adds one sub-command whose parser carries
``set_defaults(func=run)``; ``run(args)`` returns the process exit code. ``service.cli`` imports the modules
listed in ``COMMANDS``, in this order (the order of ``qsam --help``); one that fails to import is an error.
"""

COMMANDS = ["replay", "run", "demo"]
