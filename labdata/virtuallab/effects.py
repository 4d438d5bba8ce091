"""The catalogue of virtual-lab effects, collected from the generator modules.

An effect is a physical or instrumental phenomenon that a generator can add
to its data on request (a nonlinearity in an element, a rig effect in the
drill-off runs ...) so that an analysis can be tested on data holding an
effect its model does not declare. Each generator module declares its own
``EFFECTS: dict[str, str]`` (name -> description); this module gathers them,
maps every effect to the record kind(s) it changes and validates the names a
user asks for.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType

from ..errors import BitrockError, InputError

__all__ = ["GENERATORS", "Effect", "GeneratorMissingError", "generator_module",
           "available_effects", "resolve_effects", "effects_for"]

# Generator module (in this package) -> the record kind it produces.
GENERATORS = {"actuator": "actuator", "drilloff": "drilloff", "cuttings": "sieve", "ae": "ae"}


class GeneratorMissingError(BitrockError, ImportError):
    """A virtual-lab generator module is not installed (or failed to import)."""


@dataclass(frozen=True)
class Effect:
    """One switchable effect.

    Attributes
    ----------
    name : str
        Name used on the command line (``bitrock synth --effect NAME``).
    kinds : tuple of str
        Record kinds whose data it changes (``actuator``, ``drilloff``, ``sieve``, ``ae``).
    modules : tuple of str
        Generator modules that declare it.
    description : str
        What it does, in words.
    """

    name: str
    kinds: tuple[str, ...]
    modules: tuple[str, ...]
    description: str

    def to_dict(self) -> dict:
        return {"name": self.name, "kinds": list(self.kinds), "modules": list(self.modules),
                "description": self.description}


def generator_module(name: str) -> ModuleType:
    """Import ``labdata.virtuallab.<name>``; raise `GeneratorMissingError` naming it."""
    if name not in GENERATORS:
        raise InputError(f"unknown generator module {name!r} (one of {', '.join(GENERATORS)})")
    full = f"{__package__}.{name}"
    try:
        return importlib.import_module(full)
    except ModuleNotFoundError as exc:
        if exc.name == full:
            raise GeneratorMissingError(
                f"virtual-lab generator {full} is missing: the {GENERATORS[name]} records "
                "cannot be generated") from None
        raise GeneratorMissingError(
            f"virtual-lab generator {full} cannot be imported: {exc}") from exc
    except ImportError as exc:
        raise GeneratorMissingError(
            f"virtual-lab generator {full} cannot be imported: {exc}") from exc


def available_effects() -> dict[str, Effect]:
    """Every effect the generators declare, sorted by name.

    Raises
    ------
    GeneratorMissingError
        If a generator module is missing (its effects would be unknown).
    """
    found: dict[str, tuple[list[str], list[str], list[str]]] = {}
    for modname, kind in GENERATORS.items():
        mod = generator_module(modname)
        declared = getattr(mod, "EFFECTS", None)
        if not isinstance(declared, dict):
            raise GeneratorMissingError(
                f"virtual-lab generator {mod.__name__} declares no EFFECTS dict")
        for name, description in declared.items():
            kinds, mods, descs = found.setdefault(str(name), ([], [], []))
            if kind not in kinds:
                kinds.append(kind)
            mods.append(modname)
            descs.append(f"{kind}: {description}")
    # One module: its description as written; several: each prefixed with its kind.
    return {name: Effect(name, tuple(k), tuple(m),
                         d[0].split(": ", 1)[1] if len(d) == 1 else "; ".join(d))
            for name, (k, m, d) in sorted(found.items())}


def resolve_effects(names) -> frozenset[str]:
    """Validate effect names; return them as a frozenset.

    Parameters
    ----------
    names : iterable of str
        Effects asked for (duplicates allowed).

    Raises
    ------
    InputError
        If a name is not declared by any generator; the message lists the valid ones.
    """
    if isinstance(names, str):
        names = [names]
    names = [str(n) for n in (names or ())]
    if not names:
        return frozenset()
    valid = available_effects()
    unknown = sorted({n for n in names if n not in valid})
    if unknown:
        listing = ", ".join(f"{e.name} ({'/'.join(e.kinds)})" for e in valid.values())
        raise InputError(
            f"unknown effect{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
            f"valid effects: {listing or 'none declared'}")
    return frozenset(names)


def effects_for(module: str | ModuleType, effects) -> frozenset[str]:
    """The subset of ``effects`` that generator ``module`` declares."""
    mod = generator_module(module) if isinstance(module, str) else module
    declared = getattr(mod, "EFFECTS", {}) or {}
    return frozenset(e for e in effects if e in declared)
