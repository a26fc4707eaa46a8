"""The commands of ``python -m drillsmt``: one module per verb.

Each module has ``add_parser(subparsers)``, which registers its arguments,
and ``run(args) -> int``, which does the work and returns the exit code.
``add_parser`` imports nothing heavy (defaults come from ``drillsmt.options``),
so that building the command line loads no engine; ``run`` imports the
engine it drives (the checker, ``dynamics.fuzz`` with Hypothesis, the
simulator with numpy, ...). ``common`` holds what the commands share:
finding the models, reading archives, errors, exit codes and Ctrl-C.

What a command must never do: decide or change a verdict (the checker
does), or write a module global of another module (settings travel in an
``options.Options`` or in arguments).
"""

# in the order of ``drillsmt --help``
NAMES = ("check", "export", "mutate", "simulate", "fuzz", "bmc", "bench", "upgrade", "monitor")
