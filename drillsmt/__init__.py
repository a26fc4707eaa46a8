"""drillsmt: check hybrid-system safety models (KeYmaera X .kyx archives) with Z3.

Layers, imported one way only:
  frontend  (.kyx text -> immutable IR)  ->  logic (proof rules -> obligations)
  backends  (obligations -> SMT-LIB -> Z3)  ->  checker (verdicts)  ->  report, cli.
Only the rules (logic), the translation (backends) and the checker can make a
verdict "proved"; reports and the command line only print results.
"""

__version__ = "0.1.0"
