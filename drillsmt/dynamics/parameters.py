"""Concrete parameter sets for simulation (encodings/parameters.toml).

A parameter file has one TOML table per family of models, with the
constants (``[drill]``), the initial state (``[drill.initial]``) and what a
simulated controller asks for at each ``x := *`` (``[drill.inputs]``). A
model takes the table whose constants cover its own. Parameters feed
simulation and plots only: a proof quantifies over all constants, and
nothing here reaches a verdict.
"""

from __future__ import annotations

import os
try:
    import tomllib
except ImportError:          # Python 3.10: the same parser, as a package
    import tomli as tomllib
from dataclasses import dataclass
from fractions import Fraction
from typing import Dict, Optional, Tuple

from ..errors import DrillsmtError
from ..options import ENCODINGS

DEFAULT_FILE = os.path.join(ENCODINGS, "parameters.toml")   # the checkout's or the package's


class ParameterError(DrillsmtError):
    """A parameter file that cannot be read or does not fit the model."""


@dataclass(frozen=True)
class ParameterSet:
    name: str                                   # the TOML table, e.g. "drill"
    constants: Tuple[Tuple[str, Fraction], ...]
    initial: Tuple[Tuple[str, Fraction], ...]
    inputs: Tuple[Tuple[str, Fraction], ...]

    def values(self) -> Dict[str, Fraction]:
        """Constants and initial state, as one start environment."""
        return dict(self.constants + self.initial)


def _number(path: str, where: str, v) -> Fraction:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ParameterError(f"{path}: {where}: expected a number, found {v!r}")
    return Fraction(str(v))            # the decimal as written, exactly


def load(path: str = DEFAULT_FILE) -> Dict[str, ParameterSet]:
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as e:
        raise ParameterError(f"{path}: cannot read: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{path}: {e}") from None
    out = {}
    for name, table in data.items():
        if not isinstance(table, dict):
            raise ParameterError(f"{path}: {name}: expected a table")
        consts, parts = [], {"initial": [], "inputs": []}
        for k, v in table.items():
            if k in parts:
                if not isinstance(v, dict):
                    raise ParameterError(f"{path}: [{name}.{k}]: expected a table")
                parts[k] = [(x, _number(path, f"{name}.{k}.{x}", y)) for x, y in v.items()]
            else:
                consts.append((k, _number(path, f"{name}.{k}", v)))
        out[name] = ParameterSet(name, tuple(sorted(consts)), tuple(sorted(parts["initial"])),
                                 tuple(sorted(parts["inputs"])))
    return out


def for_model(constants, sets: Dict[str, ParameterSet], name: Optional[str] = None,
              path: str = DEFAULT_FILE) -> ParameterSet:
    """The set named ``name``, or the one whose constants cover the model's
    (the smallest such, so that a family's own table wins)."""
    if name is not None:
        if name not in sets:
            raise ParameterError(f"{path}: no table [{name}] (there are: {', '.join(sets)})")
        chosen = sets[name]
    else:
        fits = [s for s in sets.values() if set(constants) <= {k for k, _ in s.constants}]
        if not fits:
            raise ParameterError(f"{path}: no table gives every constant of the model "
                                 f"({', '.join(sorted(constants))})")
        chosen = min(fits, key=lambda s: (len(s.constants), s.name))
    missing = sorted(set(constants) - {k for k, _ in chosen.constants})
    if missing:
        raise ParameterError(f"{path}: [{chosen.name}] lacks {', '.join(missing)}")
    return chosen
