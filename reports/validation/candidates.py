"""The library of candidate effects the loop can trace a residual to.

Each candidate is a physical mechanism with the model change it implies and
the data it needs (`Candidate`). `drilling_candidates` are changes of the
bit-rock ROM's laws (`reports.validation.rom.EFFECT_LAWS`);
`damper_candidates` are terms of a damper response surface. `generic_candidates`
adds, for every recorded variable that the model does not use and that no
physical candidate already explains, a generic term in that variable -- so a
residual caused by something no one thought of still points at the column
that carries it.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pandas as pd

from labdata.errors import InputError

from .rom import BOUNCE_LOAD_RATIO, BitRockROM, is_rigid

__all__ = ["Candidate", "drilling_candidates", "damper_candidates", "generic_candidates",
           "candidate_library", "dem_candidates", "DRILLING_EXCLUDE", "DAMPER_EXCLUDE"]


@dataclass(frozen=True)
class Candidate:
    """One candidate effect.

    Attributes
    ----------
    name : str
        Short name (the drilling ones match `labdata.virtuallab.drilloff.EFFECTS`).
    mechanism : str
        The physics in words.
    change : str
        What it changes in the model (a law or a formula term).
    needs : tuple of str
        Columns it needs.
    effect : str
        Argument of the model's ``with_effect``.
    size_params : tuple of str
        Fitted parameters that give its size.
    claims : tuple of str
        Recorded variables it explains (they get no generic candidate).
    kind : str
        ``physical`` or ``generic``.
    """

    name: str
    mechanism: str
    change: str
    needs: tuple
    effect: str
    size_params: tuple
    claims: tuple = ()
    kind: str = "physical"
    check: object = None  # callable(table) -> str or None (why not applicable)

    def applicable(self, table) -> tuple[bool, str]:
        """Whether the table carries the data this candidate needs, and why not."""
        for c in self.needs:
            if c not in table.columns:
                return False, f"needs column {c!r}"
            v = table[c]
            if pd.api.types.is_numeric_dtype(v) and not np.all(np.isfinite(v.to_numpy(float))):
                return False, f"column {c!r} has missing values"
        if self.check is not None:
            why = self.check(table)
            if why:
                return False, why
        return True, ""


def _varies(col, rel=1e-3):
    def check(t):
        v = t[col].to_numpy(float)
        scale = max(np.abs(np.mean(v)), 1e-12)
        if np.std(v) <= rel * scale or len(np.unique(np.round(v, 12))) < 3:
            return f"{col!r} does not vary in this table"
        return None
    return check


def _bhp_present(t):
    v = t["bhp_psi"].to_numpy(float)
    if np.max(np.abs(v)) < 5.0:  # gauge noise at atmospheric pressure
        return "bottom-hole pressure is atmospheric (|bhp| < 5 psi) throughout"
    return None


def _compliant_present(t):
    if all(is_rigid(v) for v in t["compliance"]):
        return "no compliant (pVARD) setting in the table"
    return None


def _bouncing(t):
    r = t["wob_sd_kN"].to_numpy(float) / np.maximum(t["wob_kN"].to_numpy(float), 1e-9)
    comp = ~np.array([is_rigid(v) for v in t["compliance"]])
    if not np.any((r > BOUNCE_LOAD_RATIO) & comp):
        return f"no compliant step with dynamic load ratio sd(W)/W > {BOUNCE_LOAD_RATIO}"
    return None


def drilling_candidates() -> list[Candidate]:
    """Physical candidates for drill-off ROP (changes of the ROM's laws)."""
    return [
        Candidate("rpm_sag", "actual rotary speed departs from the rated one (sags with WOB)",
                  "measured rpm into the kinematics: N <- N (N_meas/N)^theta", ("rpm",),
                  "rpm_sag", ("theta",), ("rpm", "rpm_sd"), check=_varies("rpm")),
        Candidate("bit_wear", "cutters wear with the depth drilled (run order)",
                  "wear state in the cutting law: k <- k/(1 + omega L_cum)",
                  ("cum_depth_m",), "bit_wear", ("omega_per_m",),
                  ("cum_depth_m", "run_order"), check=_varies("cum_depth_m")),
        Candidate("bhp_holddown", "chip hold-down by bottom-hole pressure",
                  "effective strength UCS (1 + q p/100 psi)", ("bhp_psi",), "bhp_holddown",
                  ("q_per_100psi",), ("bhp_psi",), check=_bhp_present),
        Candidate("spring_closure", "the pVARD spring stack goes flat at high WOB",
                  "flat-load stop in the spring law: compliance benefit -> 0 from W_open "
                  "to W_flat", ("compliance", "wob_kN"), "spring_closure",
                  ("w_open_kN", "span_kN"), ("vib_amplitude_mm", "vib_freq_Hz"),
                  check=_compliant_present),
        Candidate("bit_bounce", "a compliant bit leaves the rock at low WOB",
                  "depth of cut x (1 - beta) on steps with dynamic load ratio > "
                  f"{BOUNCE_LOAD_RATIO}", ("compliance", "wob_sd_kN"), "bit_bounce",
                  ("beta_bounce",), ("wob_sd_kN",), check=_bouncing),
        Candidate("poor_cleaning", "imperfect bottom-hole cleaning: cuttings reground",
                  "regrinding: ROP <- ROP/(1 + c ROP)", (), "poor_cleaning", ("c_h_per_m",),
                  ("flow_gpm",)),
        Candidate("load_sharing", "cutter count or load sharing differs from the design",
                  "threshold scales with the engaged cutters: W_t <- rho W_t", ("cutters",),
                  "load_sharing", ("rho",), ("cutters",)),
    ]


def dem_candidates() -> list[Candidate]:
    """Candidates for ROP against the DEM surrogate: the drilling ones, a level and the
    size of the DEM's compliance benefit."""
    return drilling_candidates() + [
        Candidate("dem_scale", "the 2-D single-cutter DEM's cutter width and geometry differ "
                  "from the bit's: a constant factor on its depth of cut",
                  "depth of cut x s", (), "dem_scale", ("dem_scale",)),
        Candidate("tool_benefit", "the DEM's one-cutter 2-D tool dynamics over- or "
                  "understate the compliance benefit", "g <- 1 + kappa (g - 1), g = "
                  "d_setting/d_rigid of the DEM", ("compliance",), "tool_benefit",
                  ("kappa_tool",), check=_compliant_present)]


def damper_candidates() -> list[Candidate]:
    """Physical candidates for a damper K or C response surface (formula terms)."""
    return [
        Candidate("preload", "stiffness/damping depend on the static preload (stack stiffening)",
                  "+ preload_kn", ("preload_kn",), "preload_kn", ("preload_kn",),
                  ("preload_kn",), check=_varies("preload_kn")),
        Candidate("amplitude", "amplitude dependence beyond the quadratic (hardening)",
                  "+ I(x**3)", ("amplitude_mm",), "I(x**3)", ("I(x ** 3)",),
                  check=_varies("amplitude_mm")),
        Candidate("friction", "Coulomb friction: equivalent viscous damping 4F/(pi omega X)",
                  "+ I(1/(x*y))", ("amplitude_mm", "frequency_hz"), "I(1 / (x * y))",
                  ("I(1 / (x * y))",), check=_varies("amplitude_mm")),
        Candidate("frequency", "viscoelastic rate dependence (log frequency)",
                  "+ np.log(y)", ("frequency_hz",), "np.log(y)", ("np.log(y)",),
                  check=_varies("frequency_hz")),
    ]


# responses, their intervals and bookkeeping: never generic explanatory variables
DRILLING_EXCLUDE = (r"^rop", r"^doc", r"^mse", r"^torque", r"_se_", r"_ci_", r"^n_samples$",
                    r"^step$", r"^t_(start|end)_s$", r"^fit_(start|end)_s$", r"^wob_kgf$",
                    r"^source$", r"^run$", r"^spp", r"^drilled_m$")
DAMPER_EXCLUDE = (r"stiffness", r"damping", r"^loss", r"^phase", r"_value", r"_flagged",
                  r"_verdict", r"^energy", r"^harmonic", r"^joint", r"^slope", r"_ci",
                  r"^nonlinear", r"^record", r"^source$", r"^path$", r"^x$", r"^y$",
                  r"^cycles", r"^sample_rate", r"_se$")


def generic_candidates(table, model, claimed=(), exclude=()) -> list[Candidate]:
    """A generic candidate for every recorded numeric variable the model does not use.

    Parameters
    ----------
    table : pandas.DataFrame
        The data.
    model : object
        The model (its ``used_columns()`` are skipped).
    claimed : iterable of str
        Variables a physical candidate already explains.
    exclude : iterable of str
        Regular expressions of columns that are responses or bookkeeping.
    """
    used = set(model.used_columns()) | set(claimed)
    rom_like = isinstance(model, BitRockROM)  # ROM and DEM model: exp(beta z) factors
    out = []
    for c in table.columns:
        c = str(c)
        if c in used or any(re.search(p, c) for p in exclude):
            continue
        if not pd.api.types.is_numeric_dtype(table[c]) or pd.api.types.is_bool_dtype(table[c]):
            continue
        v = table[c].to_numpy(float)
        if not np.all(np.isfinite(v)):
            continue
        if np.std(v) <= 1e-9 * max(np.abs(np.mean(v)), 1.0) or len(np.unique(v)) < 3:
            continue
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", c):
            continue
        out.append(Candidate(f"generic:{c}", f"an unmodelled dependence on {c}",
                             f"factor exp(beta z({c}))" if rom_like else f"+ {c}", (c,),
                             f"generic:{c}", (f"beta_{c}" if rom_like else c,),
                             kind="generic"))
    return out


def candidate_library(kind, names=None) -> list[Candidate]:
    """Physical candidates of a kind (``drilling`` or ``damper``), optionally by name.

    Raises
    ------
    InputError
        An unknown kind or candidate name.
    """
    libs = {"drilling": drilling_candidates, "damper": damper_candidates,
            "dem": dem_candidates}
    if kind not in libs:
        raise InputError(f"candidate library {kind!r}: expected 'drilling', 'dem' or 'damper'")
    lib = libs[kind]()
    if names is None:
        return lib
    known = {c.name: c for c in lib}
    bad = [n for n in names if n not in known and n != "generic"]
    if bad:
        raise InputError(f"--candidates: unknown {bad}; known for {kind}: {sorted(known)} "
                         "and 'generic'")
    return [known[n] for n in names if n in known]
