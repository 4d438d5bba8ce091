"""The library of candidate effects the loop can trace a residual to.

Each candidate is a physical mechanism with the model change it implies and
the data it needs (`Candidate`). `drilling_candidates` are changes of the
bit-rock ROM's laws (`reports.validation.rom.EFFECT_LAWS`);
`damper_candidates` are terms of a damper response surface. `generic_candidates`
adds, for every recorded variable that the model does not use and that no
physical candidate already explains, a generic term in that variable -- so a
residual caused by something no one thought of still points at the column
that carries it. A categorical column or metadata key (a rock batch, an
operator, a test day, a bit serial) becomes a group candidate (``group:<col>``:
one offset per level, `reports.validation.rom`), held out by whole groups like
every candidate: a level seen only in the held-out rows predicts no offset.

Every candidate carries a ``role``: ``physical`` (a mechanism or a measured
physical variable), ``design`` (a set-up choice: bit, cutters, back rake, rock
batch, operator), ``calendar`` (year, date, test day, run order: it stands for
drift or a change of set-up, not for a physical cause) or ``identifier`` (a
serial number, a sample name: its values name rows, they cannot be tested on
rows they were not learned from). `confounded_sets` groups the candidates the
data cannot tell apart (|r| >= 0.95, a variance-inflation factor >= 10, or the
same partition of the rows).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pandas as pd

from labdata.errors import InputError

from .rom import BOUNCE_LOAD_RATIO, BitRockROM, is_rigid

__all__ = ["ROLES", "column_role", "confounded_sets", "Candidate", "drilling_candidates", "damper_candidates", "generic_candidates",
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
        ``physical``, ``generic`` (a numeric column) or ``group`` (a categorical one).
    role : str
        ``physical``, ``design``, ``calendar`` or ``identifier`` (`ROLES`).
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
    role: str = "physical"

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


def _rpm_sag_check(t):
    why = _varies("rpm")(t)
    if why:
        return why
    if "rated_rpm" in t.columns and np.allclose(pd.to_numeric(t["rated_rpm"], errors="coerce"),
                                                pd.to_numeric(t["rpm"], errors="coerce")):
        return "rated_rpm is the measured rpm (no set-point recorded): no sag to trace"
    return None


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
                  "rpm_sag", ("theta",), ("rpm", "rpm_sd"), check=_rpm_sag_check),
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


ROLES = {
    "physical": "a physical variable or mechanism",
    "design": "a design or set-up variable (bit, cutters, rock batch, operator): a "
              "difference between set-ups, whose physics the design does not isolate",
    "calendar": "a calendar or sequence variable: it stands for drift or a change of "
                "set-up, not for a physical cause",
    "identifier": "an identifier: its values name rows or runs",
}
_CALENDAR = re.compile(r"(^|_)(year|yr|date|day|days|month|week|time|timestamp|datetime|"
                       r"order|sequence|seq|shift|hour|session|campaign|season)(_|$)", re.I)
_IDENT = re.compile(r"(^|_)(id|serial|sn|name|file|filename|path|source|sample|label|"
                    r"uuid|hash|sha256)(_|$)", re.I)
_DESIGN = re.compile(r"(rake|cutter|blade|bit|nozzle|batch|operator|rig|setting|compliance|"
                     r"design|type|material|mix|config|washer|ring|stack|chamfer|profile|"
                     r"lot|supplier|vendor|crew)", re.I)


def column_role(name, values=None) -> str:
    """Role of a recorded variable, from its name and values (`ROLES`).

    Calendar/sequence and identifier names first (``year``, ``test_day``,
    ``run_order``; ``bit_serial``, ``sample_id``), then design names (``back_rake_deg``,
    ``cutter_diameter_in``, ``batch``, ``operator``); any other categorical column
    is a design variable, any other numeric one a physical variable.
    """
    n = str(name)
    if _CALENDAR.search(n):
        return "calendar"
    if _IDENT.search(n):
        return "identifier"
    if _DESIGN.search(n):
        return "design"
    if values is not None and not _is_number_column(values):
        return "design"
    return "physical"


def _is_number_column(v):
    return pd.api.types.is_numeric_dtype(v) and not pd.api.types.is_bool_dtype(v)


def _identifier_check(col, groups):
    """Not applicable when every level of ``col`` lies in one held-out group only."""
    def check(t):
        g = np.asarray([str(x) for x in groups], dtype=object) if groups is not None \
            else np.arange(len(t)).astype(str)
        lab = np.asarray([str(x) for x in t[col]], dtype=object)
        spread = pd.Series(g).groupby(lab).nunique()
        if (spread <= 1).all():
            return (f"identifier: each value of {col!r} belongs to a single held-out group "
                    "(run), so its effect cannot be tested on rows it was not learned from")
        return None
    return check


def generic_candidates(table, model, claimed=(), exclude=(), groups=None,
                       max_levels=None) -> list[Candidate]:
    """A candidate for every recorded variable the model does not use.

    A numeric column with at least two values gives a generic term in it (``generic:<c>``);
    a categorical one (text, booleans) with 2 to ``max_levels`` levels a group effect
    (``group:<c>``), not applicable when every level lies in one held-out group (an
    identifier). Each is labelled with its `column_role`.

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
    groups : array_like, optional
        Held-out group of each row (default: each row its own).
    max_levels : int, optional
        Most levels of a categorical candidate (default: the rows; one level per row is
        listed as an identifier, not tested).
    """
    used = set(model.used_columns()) | set(claimed)
    rom_like = isinstance(model, BitRockROM)  # ROM and DEM model: exp(beta z) factors
    n = len(table)
    max_levels = n if max_levels is None else max_levels
    out = []
    for c in table.columns:
        c = str(c)
        if c in used or any(re.search(p, c) for p in exclude):
            continue
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", c):
            continue
        col = table[c]
        if not _is_number_column(col):
            levels = col.astype(str).where(col.notna(), "<missing>").nunique()
            if not 2 <= levels <= max_levels:
                continue
            out.append(Candidate(f"group:{c}", f"an unmodelled difference between the levels "
                                 f"of {c}", f"factor exp(b[{c}]) per level" if rom_like else
                                 f"+ offset per level of {c} (sum to zero)",
                                 (c,), f"group:{c}", (), kind="group",
                                 check=_identifier_check(c, groups),
                                 role=column_role(c, col)))
            continue
        v = col.to_numpy(float)
        if not np.all(np.isfinite(v)):
            continue
        if np.std(v) <= 1e-9 * max(np.abs(np.mean(v)), 1.0) or len(np.unique(v)) < 2:
            continue
        out.append(Candidate(f"generic:{c}", f"an unmodelled dependence on {c}",
                             f"factor exp(beta z({c}))" if rom_like else f"+ {c}", (c,),
                             f"generic:{c}", (f"beta_{c}" if rom_like else c,),
                             kind="generic", role=column_role(c, col)))
    return out


def _codes(v):
    return pd.factorize(pd.Series([str(x) for x in v]))[0]


def _r2(y, x):
    """R^2 of y on the columns of x (with a constant), by least squares."""
    x = np.column_stack([np.ones(len(y)), x])
    beta = np.linalg.lstsq(x, y, rcond=None)[0]
    r = y - x @ beta
    ss = float(np.sum((y - y.mean()) ** 2))
    return 1.0 - float(np.sum(r * r)) / ss if ss > 0 else 1.0


def confounded_sets(table, columns, r_max=0.95, vif_max=10.0) -> dict:
    """Which columns the data cannot tell apart.

    Two columns are confounded when their values are collinear within the data:
    numeric with |r| >= ``r_max``; one numeric column's variance-inflation factor
    against the others >= ``vif_max`` (it is then grouped with the fewest others that
    explain it to R^2 >= 1 - 1/vif_max); the same partition of the rows (one-to-one
    levels, for columns with at most half as many values as rows); or a numeric
    column explained by a categorical one's levels to R^2 >= r_max^2. Groups are
    closed under these links (A ~ B and B ~ C: A, B, C).

    Parameters
    ----------
    table : pandas.DataFrame
        The data.
    columns : list of str
        The candidate variables.
    r_max, vif_max : float
        Thresholds. [-]

    Returns
    -------
    dict
        column -> ``(members, reasons)``: the sorted tuple of its group (itself included)
        and the links found, e.g. ``"year ~ back_rake_deg: r = 0.998"``.
    """
    cols = [c for c in dict.fromkeys(columns) if c in table.columns]
    n = len(table)
    parent = {c: c for c in cols}
    reasons = {c: [] for c in cols}

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    def link(a, b, why):
        parent[find(a)] = find(b)
        reasons[a].append(why)
        reasons[b].append(why)

    num = {c: table[c].to_numpy(float) for c in cols if _is_number_column(table[c])
           and np.all(np.isfinite(table[c].to_numpy(float))) and np.std(table[c]) > 0}
    codes = {c: _codes(table[c]) for c in cols}
    few = {c for c in cols if 2 <= len(set(codes[c])) <= max(2, n // 2)}
    for i, a in enumerate(cols):
        for b in cols[i + 1:]:
            if a in num and b in num:
                r = float(np.corrcoef(num[a], num[b])[0, 1])
                if abs(r) >= r_max:
                    link(a, b, f"{a} ~ {b}: r = {r:.3f}")
                    continue
            if a in few and b in few:
                pairs = len(set(zip(codes[a], codes[b])))
                if pairs == len(set(codes[a])) == len(set(codes[b])):
                    link(a, b, f"{a} ~ {b}: the same partition of the rows")
                    continue
            for cat, x in ((a, b), (b, a)):
                if cat in few and cat not in num and x in num:
                    dummies = np.eye(len(set(codes[cat])))[codes[cat]][:, 1:]
                    r2 = _r2(num[x], dummies)
                    if r2 >= r_max ** 2:
                        link(a, b, f"{x} is set by the levels of {cat}: R^2 = {r2:.3f}")
                        break
    nums = list(num)
    if len(nums) >= 3 and n > len(nums) + 1:
        z = np.column_stack([(num[c] - num[c].mean()) / num[c].std() for c in nums])
        for j, c in enumerate(nums):
            others = [k for k in range(len(nums)) if k != j]
            r2 = _r2(z[:, j], z[:, others])
            if 1.0 / max(1.0 - r2, 1e-12) < vif_max:
                continue
            # the fewest others that explain c to R^2 >= 1 - 1/vif_max (greedy)
            chosen, best = [], 0.0
            while best < 1.0 - 1.0 / vif_max and len(chosen) < len(others):
                k_best = max((k for k in others if k not in chosen),
                             key=lambda k: _r2(z[:, j], z[:, chosen + [k]]))
                chosen.append(k_best)
                best = _r2(z[:, j], z[:, chosen])
            if any(find(nums[k]) != find(c) for k in chosen):
                vif = 1.0 / max(1.0 - best, 1e-12)
                why = f"{c} ~ {' + '.join(nums[k] for k in chosen)}: VIF = {vif:.3g}"
                for k in chosen:
                    link(c, nums[k], why)
    out = {}
    for c in cols:
        members = tuple(sorted(m for m in cols if find(m) == find(c)))
        why = sorted({w for m in members for w in reasons[m]})
        out[c] = (members, why)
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
