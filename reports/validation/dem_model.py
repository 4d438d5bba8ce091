"""The DEM surrogate as a loop model: every drill-off step predicted from the DEM.

`DemRopModel` predicts a step's ROP from a fitted `DemSurrogate`
(`reports.validation.dem_surrogate`; the mapping -- WOB per cutter, strength
scaling, kinematics at rated rpm -- is stated there) with no constant fitted on
the measured data. The loop then traces the residual exactly as for the
reduced-order model: each effect the DEM lacks (rpm sag, bit wear, imperfect
cleaning, a spring stack going flat...) enters as the same law as in
`reports.validation.rom`, applied to the DEM's depth of cut:

- ``bhp_holddown``, ``bit_wear``: d <- d/(1 + q p/100), d <- d/(1 + omega L);
- ``load_sharing``: W_c <- W_c/rho (the engaged cutters carry the load);
- ``spring_closure``: the DEM's compliance benefit g = d_setting/d_rigid at the
  same W_c shrinks to 0 between W_open and W_open + span;
- ``bit_bounce``: d (1 - beta) on bouncing compliant steps;
- ``rpm_sag``: N <- N_rated (N_meas/N_rated)^theta;
- ``poor_cleaning``: ROP <- ROP/(1 + c ROP);
- ``dem_scale``: d <- s d, the 2-D single-cutter DEM's cutter width and
  geometry differ from the bit's (a level the DEM cannot know);
- ``tool_benefit``: g <- 1 + kappa (g - 1), the DEM's compliance benefit
  g = d_setting/d_rigid is over- or understated by its one-cutter, 2-D tool
  dynamics (kappa = 1: the DEM's benefit);
- generic: ROP exp(beta z(v)).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from labdata.errors import InputError

from .dem_surrogate import (PSI_PA, DemSurrogate, _check_cutters, _check_positive,
                            default_cutters_per_track, dem_step_predictions, dem_ucs_mpa,
                            fit_dem_surrogate, read_dem_sweep)
from .rom import BOUNCE_LOAD_RATIO, EFFECT_LAWS, BitRockROM, _col, is_rigid

__all__ = ["DemRopModel", "DEM_EFFECT_LAWS", "as_surrogate"]

DEM_EFFECT_LAWS = dict(EFFECT_LAWS, dem_scale=(
    ("dem_scale",), "wob_kN", "2-D DEM to bit: depth of cut x s (cutter width, geometry)"),
    tool_benefit=(("kappa_tool",), "compliance",
                  "DEM compliance benefit scaled: g <- 1 + kappa (g - 1)"))
_DEM_ONLY = ("dem_scale", "tool_benefit")


def as_surrogate(sweep, law="power") -> DemSurrogate:
    """A `DemSurrogate` from a surrogate, a sweep table or a sweep CSV path."""
    if isinstance(sweep, DemSurrogate):
        return sweep
    if isinstance(sweep, pd.DataFrame):
        return fit_dem_surrogate(sweep, law=law)
    return fit_dem_surrogate(read_dem_sweep(sweep), str(sweep), law=law)


@dataclass(frozen=True)
class DemRopModel(BitRockROM):
    """Step ROP from the DEM surrogate, plus the effects the loop adds.

    Parameters
    ----------
    surrogate : DemSurrogate
        Fitted on a DEM sweep.
    ucs_dem_mpa : float, optional
        UCS of the DEM specimen; default `dem_ucs_mpa`. [MPa]
    cutters_per_track : int, optional
        See `dem_step_predictions`. [-]
    setting_map : tuple of (str, str), optional
        Step compliance label -> surrogate setting.
    """

    surrogate: DemSurrogate = None
    ucs_dem_mpa: float = None
    cutters_per_track: int = None
    setting_map: tuple = ()
    name = "dem-surrogate"

    def __post_init__(self):
        super().__post_init__()
        if not isinstance(self.surrogate, DemSurrogate):
            raise InputError("DemRopModel: surrogate must be a fitted DemSurrogate "
                             "(fit_dem_surrogate)")
        if self.ucs_dem_mpa is None:
            object.__setattr__(self, "ucs_dem_mpa", dem_ucs_mpa())

    def with_effect(self, effect):
        if effect in _DEM_ONLY:
            return replace(self, effects=self.effects + (effect,))
        return super().with_effect(effect)

    def used_columns(self) -> set:
        cols = {"wob_kN", "ucs_mpa", "compliance", "rated_rpm", "cutters", self.target}
        if self.surrogate.pressure_term:
            cols.add("bhp_psi")
        for e in self.effects:
            cols.add(DEM_EFFECT_LAWS[e][1])
        return cols | set(self.generic)

    def describe(self) -> list[str]:
        form = ("ln d = a_s + b_s ln W_c - c P" if self.surrogate.law == "power"
                else "d = b_s (W_c - W0_s) - c P")
        sur = self.surrogate
        warn = (f"; {sur.n_unsettled} of {sur.n_rows} DEM runs had not settled within the cut "
                "(transient DOC)" if sur.n_unsettled else "")
        return [f"base: DEM surrogate ({sur.source}) {form}, "
                f"d x UCS_DEM/UCS ({self.ucs_dem_mpa:.4g} MPa), ROP = n_track d N_rated{warn}"] + \
            [f"{e}: {DEM_EFFECT_LAWS[e][2]}" for e in self.effects] + \
            [f"generic: exp(beta z({c}))" for c in self.generic]

    def _fixed(self, d):
        return {}

    def _few_parameters(self):
        return True

    def _spec(self, d):
        names, x0, lo, hi = [], [], [], []

        def add(n, v, a, b):
            names.append(n); x0.append(v); lo.append(a); hi.append(b)  # noqa: E702
        rest = replace(self, effects=tuple(e for e in self.effects if e not in _DEM_ONLY))
        if "dem_scale" in self.effects:
            add("dem_scale", 1.0, 1e-3, 1e3)
        if "tool_benefit" in self.effects:
            add("kappa_tool", 1.0, 0.0, 10.0)
        BitRockROM._spec_effects(rest, d, add)
        return names, np.array(x0, float), np.array(lo, float), np.array(hi, float)

    def calibrate(self, table):
        raise InputError("the DEM model takes no constant from measured data (calibrate "
                         "applies to the reduced-order model)")

    def _data(self, table, where="DemRopModel"):
        d = BitRockROM._data(replace(self, effects=tuple(e for e in self.effects
                                                         if e not in _DEM_ONLY)), table, where)
        sur = self.surrogate
        d["cutters"] = _col(table, "cutters", where)
        smap = dict(self.setting_map)
        setting = np.array([str(smap.get(str(c), c)) for c in d["label"]], dtype=object)
        unknown = sorted(set(setting) - set(sur.seed_sd))
        if unknown:
            raise InputError(f"{where}: compliance setting(s) {unknown} not in the DEM sweep "
                             f"{sur.source} (swept: {sur.settings})")
        pr = sur.params
        b = np.array([pr.get(f"b_{s}", pr.get("b", np.nan)) for s in setting])
        d["sa"] = np.array([pr[f"a_{s}"] for s in setting])
        d["sb"] = b
        p_mpa = (np.maximum(_col(table, "bhp_psi", where), 0.0) * PSI_PA / 1e6
                 if sur.pressure_term and "bhp_psi" in table.columns else np.zeros(len(table)))
        d["cp"] = pr.get("c_per_MPa", 0.0) * p_mpa
        rigid = [s for s in sur.settings if is_rigid(s)]
        if rigid:
            r = rigid[0]
            d["ra"] = np.full(len(table), pr[f"a_{r}"])
            d["rb"] = np.full(len(table), pr.get(f"b_{r}", pr.get("b", np.nan)))
        elif {"spring_closure", "tool_benefit"} & set(self.effects):
            raise InputError(f"{where}: spring_closure and tool_benefit need a rigid setting "
                             f"in the DEM sweep (swept: {sur.settings})")
        _check_positive(where, {"wob_kN": d["wob_kN"], "rated_rpm": d["rated_rpm"],
                                "ucs_mpa": d["ucs_mpa"]})
        _check_cutters(where, d["cutters"])
        d["wc"] = d["wob_kN"] / d["cutters"]
        d["u"] = self.ucs_dem_mpa / d["ucs_mpa"]
        d["nt"] = (default_cutters_per_track(d["cutters"]) if self.cutters_per_track is None
                   else np.full(len(table), float(self.cutters_per_track)))
        if "bit_bounce" in self.effects:
            d["bounce"] = (d["wob_sd_kN"] / np.maximum(d["wob_kN"], 1e-9) > BOUNCE_LOAD_RATIO) \
                & ~np.array([is_rigid(v) for v in d["label"]])
        return d

    def predict_arrays(self, d, p):
        """ROP from the surrogate with the active effects. [m/h]"""
        wc = d["wc"] / p["rho"] if "load_sharing" in self.effects else d["wc"]
        law = self.surrogate.doc_m_from_terms
        doc = law(d["sa"], d["sb"], wc, d["cp"]) * d["u"]  # [m] in the measured rock
        if {"spring_closure", "tool_benefit"} & set(self.effects):
            dr = law(d["ra"], d["rb"], wc, d["cp"]) * d["u"]
            gm1 = doc / dr - 1.0
            if "tool_benefit" in self.effects:
                gm1 = gm1 * p["kappa_tool"]
            if "spring_closure" in self.effects:
                wf = p["w_open_kN"] + p["span_kN"]
                gm1 = gm1 * np.clip((wf - d["wob_kN"]) / p["span_kN"], 0.0, 1.0)
            doc = dr * (1.0 + gm1)
        if "dem_scale" in self.effects:
            doc = doc * p["dem_scale"]
        if "bhp_holddown" in self.effects:
            doc = doc / (1.0 + p["q_per_100psi"] * d["bhp_psi"] / 100.0)
        if "bit_wear" in self.effects:
            doc = doc / (1.0 + p["omega_per_m"] * d["cum_depth_m"])
        if "bit_bounce" in self.effects:
            doc = doc * np.where(d["bounce"], 1.0 - p["beta_bounce"], 1.0)
        n = d["rated_rpm"]
        if "rpm_sag" in self.effects:
            n = n * (d["rpm"] / n) ** p["theta"]
        return self._rop_effects(d["nt"] * doc * n * 60.0, d, p)

    def prediction_interval(self, table, confidence=0.95) -> pd.DataFrame:
        """The base DEM prediction per step with its seed-scatter interval (no effects;
        `BitRockROM`-style constants such as ``dem_scale`` are not in it, so the loop
        attaches it only to an initial model without effects)."""
        return dem_step_predictions(self.surrogate, table, self.ucs_dem_mpa,
                                    self.cutters_per_track, dict(self.setting_map), confidence)
