"""Per-record pipeline: condition -> four estimators -> diagnostics, and result objects.

`analyze_record` (an `labdata.records.ActuatorRecord`) and `analyze_arrays` (plain arrays)
return a `RecordAnalysis`; `analyze_records` runs many and keeps the failures with their
messages; `results_table` turns analyses into one DataFrame row per record, the table that
`damper.surfaces` fits and `damper.diagnostics.dependence_tests` reads.

The headline ``stiffness_kN_mm`` / ``damping_Ns_mm`` of a record are the harmonic
(complex-stiffness) values: they are the first-harmonic equivalents every linear estimator
converges to, and the one estimator unaffected by velocity noise.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

from labdata.errors import BitrockError, InputError

from .conditioning import MIN_CYCLES, FREQUENCY_TOLERANCE, Conditioned, condition
from .diagnostics import Diagnostic, record_diagnostics
from .estimators import METHODS, Estimate, estimate_all

__all__ = ["RecordAnalysis", "analyze_arrays", "analyze_record", "analyze_records",
           "results_table", "HEADLINE_METHOD", "FLAG_DIAGNOSTICS"]

HEADLINE_METHOD = "harmonic"
# diagnostics whose flag means "this element is not a linear spring-damper here"
FLAG_DIAGNOSTICS = ("force_distortion", "restoring_force", "coulomb_friction", "yield_friction",
                    "agreement")
# quality diagnostics (not nonlinearity): the record's QC notes as diagnostics
QC_DIAGNOSTICS = ("frequency_metadata", "cycle_count", "sampling", "metadata_estimated")
_META_COPY = ("element", "rings", "preload_kn", "batch", "temperature_c", "run", "record")


@dataclass
class RecordAnalysis:
    """Everything known about one actuator record after analysis.

    Attributes
    ----------
    name, source : str
        Record name and file.
    meta : dict
        Record metadata.
    conditioned : Conditioned
        Conditioned signals and kept cycles.
    estimates : dict of str to Estimate
        One per method.
    diagnostics : dict of str to Diagnostic
        Per-record diagnostics.
    restoring_force_terms : dict
        Term table of the restoring-force fit (``results``: statsmodels results).
    model_fit : damper.models.ModelSelection or None
        Force laws fitted to the measured force (``analyze_arrays(..., model=...)``).
    """

    name: str
    source: str
    meta: dict
    conditioned: Conditioned
    estimates: dict
    diagnostics: dict = field(default_factory=dict)
    restoring_force_terms: dict = field(default_factory=dict)
    model_fit: object = None

    @property
    def stiffness_kN_mm(self) -> float:
        """Headline (harmonic) stiffness. [kN/mm]"""
        return self._headline().stiffness_kN_mm

    @property
    def damping_Ns_mm(self) -> float:
        """Headline (harmonic) damping. [N s/mm]"""
        return self._headline().damping_Ns_mm

    @property
    def nonlinear(self) -> bool:
        """True when a nonlinearity diagnostic or the estimator agreement check flags."""
        return any(self.diagnostics[d].flagged for d in FLAG_DIAGNOSTICS if d in self.diagnostics)

    def _headline(self) -> Estimate:
        return self.estimates.get(HEADLINE_METHOD) or next(iter(self.estimates.values()))

    def row(self) -> dict:
        """One flat, JSON-able row (unit in every numeric column name)."""
        c = self.conditioned
        r = {"record": self.name, "source": self.source}
        for k in _META_COPY:
            if k in self.meta and k != "record":
                r[k] = self.meta[k]
        for k, v in self.meta.items():
            if k not in r and k not in ("frequency_hz", "amplitude_mm", "sample_rate_hz") \
                    and isinstance(v, (int, float, str, bool)) and not isinstance(v, bool):
                r.setdefault(k, v)
        r.update({"frequency_hz": c.frequency_hz, "amplitude_mm": c.amplitude_mm,
                  "commanded_amplitude_mm": self.meta.get("amplitude_mm"),
                  "metadata_frequency_hz": self.meta.get("frequency_hz"),
                  "mean_force_kN": c.mean_force_kN, "cycles": c.n_cycles,
                  "ramp_up_cycles": c.dropped_cycles.get("ramp_up", 0),
                  "ramp_down_cycles": c.dropped_cycles.get("ramp_down", 0),
                  # the record's rate; the estimators ran on the decimated signal
                  "sample_rate_hz": c.sample_rate_hz * c.decimation,
                  "analysis_rate_hz": c.sample_rate_hz})
        h = self._headline()
        r["stiffness_kN_mm"] = h.stiffness_kN_mm
        r["damping_Ns_mm"] = h.damping_Ns_mm
        for m, e in self.estimates.items():
            r[f"{m}_stiffness_kN_mm"] = e.stiffness_kN_mm
            r[f"{m}_stiffness_ci_low_kN_mm"], r[f"{m}_stiffness_ci_high_kN_mm"] = \
                e.stiffness_ci_kN_mm
            r[f"{m}_damping_Ns_mm"] = e.damping_Ns_mm
            r[f"{m}_damping_ci_low_Ns_mm"], r[f"{m}_damping_ci_high_Ns_mm"] = e.damping_ci_Ns_mm
        if "harmonic" in self.estimates:
            ex = self.estimates["harmonic"].extras
            for k in ("loss_factor", "loss_factor_ci_low", "loss_factor_ci_high", "phase_deg",
                      "loss_stiffness_kN_mm"):
                r[k] = ex[k]
        for name, d in self.diagnostics.items():
            r[f"{name}_value_{d.unit}"] = d.value
            r[f"{name}_flagged"] = d.flagged
            r[f"{name}_verdict"] = d.verdict
        r["nonlinear"] = self.nonlinear
        if "yield_friction" in self.diagnostics:
            yd = self.diagnostics["yield_friction"].details
            for k in ("yield_force_kN", "yield_force_ci_low_kN", "yield_force_ci_high_kN"):
                r[k] = yd[k]
        if self.model_fit is not None:
            r["model"] = self.model_fit.chosen
            for m, fit in self.model_fit.fits.items():
                r[f"{m}_nrmse_pct"] = 100 * fit.nrmse
                r[f"{m}_correlation"] = fit.correlation
                for k, v in fit.params.items():
                    r[f"{m}_{k}"] = v
                    r[f"{m}_{k}_ci_low"], r[f"{m}_{k}_ci_high"] = fit.ci[k]
        return r

    def per_cycle(self) -> pd.DataFrame:
        """Per-cycle K and C of every method side by side."""
        out = None
        for m, e in self.estimates.items():
            df = e.per_cycle[["cycle", "t_start_s", "stiffness_kN_mm", "damping_Ns_mm"]].rename(
                columns={"stiffness_kN_mm": f"{m}_stiffness_kN_mm",
                         "damping_Ns_mm": f"{m}_damping_Ns_mm"})
            out = df if out is None else out.merge(df, on=["cycle", "t_start_s"])
        out.insert(2, "amplitude_mm", self.conditioned.cycle_amplitude_mm)
        return out

    def to_dict(self) -> dict:
        out = {"record": self.name, "source": self.source, "row": self.row(),
                "estimates": {m: e.to_dict() for m, e in self.estimates.items()},
                "diagnostics": {k: d.to_dict() for k, d in self.diagnostics.items()},
                "steps": list(self.conditioned.steps)}
        if self.model_fit is not None:
            out["model_fit"] = self.model_fit.to_dict()
        return out

    def summary(self) -> str:
        """Plain-text report of the record."""
        c = self.conditioned
        lines = [f"{self.name}: {self.meta.get('element', '?')} {self.meta.get('rings', '?')} "
                 f"rings, {c.frequency_hz:.4g} Hz, measured amplitude {c.amplitude_mm:.4g} mm, "
                 f"mean force {c.mean_force_kN:.4g} kN, {c.n_cycles} cycles",
                 f"{'method':<10} {'K [kN/mm]':>12} {'95 % CI':>22} {'C [N s/mm]':>12} "
                 f"{'95 % CI':>22}"]
        for m, e in self.estimates.items():
            lines.append(f"{m:<10} {e.stiffness_kN_mm:12.5g} "
                         f"[{e.stiffness_ci_kN_mm[0]:9.5g}, {e.stiffness_ci_kN_mm[1]:9.5g}] "
                         f"{e.damping_Ns_mm:12.5g} "
                         f"[{e.damping_ci_Ns_mm[0]:9.5g}, {e.damping_ci_Ns_mm[1]:9.5g}]")
        if "harmonic" in self.estimates:
            ex = self.estimates["harmonic"].extras
            lines.append(f"loss factor tan(delta) {ex['loss_factor']:.4g} "
                         f"[{ex['loss_factor_ci_low']:.4g}, {ex['loss_factor_ci_high']:.4g}]")
        for name, d in self.diagnostics.items():
            lines.append(f"{'!' if d.flagged else '-'} {name}: {d.verdict}")
        if self.model_fit is not None:
            lines.append(f"force law: {self.model_fit.chosen} ({self.model_fit.reason})")
            lines += [f"  {fit.summary()}" for fit in self.model_fit.fits.values()]
        return "\n".join(lines)


def _meta_float(meta, key, name):
    v = meta.get(key)
    if v is None or v == "":
        return None
    try:
        return float(v)
    except (TypeError, ValueError):
        raise InputError(f"{name}: metadata {key}={v!r} is not a number") from None


def analyze_arrays(time_s, displacement_mm, force_kN, *, velocity_mm_s=None, meta=None,
                   name=None, source="<arrays>", methods=METHODS, correct_skew=True,
                   correct_fixture=True, min_cycles=MIN_CYCLES,
                   frequency_tolerance=FREQUENCY_TOLERANCE, diagnostics=True,
                   joint_extra_terms=(), strict=False, model=None) -> RecordAnalysis:
    """Analyse one test given as arrays.

    Parameters
    ----------
    time_s, displacement_mm, force_kN : array
        Channels. [s], [mm], [kN]
    velocity_mm_s : array, optional
        Measured velocity. [mm/s]
    meta : dict, optional
        Canonical metadata (``frequency_hz``, ``amplitude_mm``, ``fixture_mass_kg``,
        ``channel_skew_s``, ``element``, ``rings``, ``preload_kn`` ...).
    name : str, optional
        Record name for messages and tables.
    source : str
        File the arrays came from.
    methods : sequence of str
        Estimators to run (default all four).
    correct_skew, correct_fixture : bool
        Apply the metadata's channel skew / fixture mass.
    min_cycles : int
        Fewest whole steady cycles accepted (default 2; fewer than 5 get a QC warning). [-]
    frequency_tolerance : float
        Relative disagreement of data and metadata frequency beyond which QC warns. [-]
    diagnostics : bool
        Run the per-record diagnostics.
    joint_extra_terms : sequence of str
        Extra regressors of the joint least-squares fit.
    strict : bool
        Refuse a metadata frequency mismatch and a record of fewer than 5 steady cycles.
    model : str, optional
        Also fit a force law to the measured force: ``linear``, ``bingham``, ``dahl``,
        ``boucwen`` or ``auto`` (see `damper.models`); stored in ``model_fit``.

    Returns
    -------
    RecordAnalysis

    Raises
    ------
    InputError
        See `damper.conditioning.condition`.
    """
    meta = dict(meta or {})
    name = name or str(meta.get("record") or meta.get("run") or "record")
    f_meta = _meta_float(meta, "frequency_hz", name)
    skew = _meta_float(meta, "channel_skew_s", name)
    mass = _meta_float(meta, "fixture_mass_kg", name)
    cond = condition(time_s, displacement_mm, force_kN, frequency_hz=f_meta,
                     velocity_mm_s=velocity_mm_s,
                     channel_skew_s=(skew or 0.0) if correct_skew else 0.0,
                     fixture_mass_kg=(mass or 0.0) if correct_fixture else 0.0,
                     min_cycles=min_cycles, frequency_tolerance=frequency_tolerance,
                     commanded_amplitude_mm=_meta_float(meta, "amplitude_mm", name), name=name,
                     strict=strict)
    est = estimate_all(cond, methods=methods, extra_terms=joint_extra_terms) \
        if "joint_ls" in methods else estimate_all(cond, methods=methods)
    diags, terms = ({}, {})
    if diagnostics:
        diags, terms = record_diagnostics(
            cond, est, commanded_amplitude_mm=_meta_float(meta, "amplitude_mm", name),
            skew_recorded=("channel_skew_s" in meta and correct_skew))
    diags.update(quality_diagnostics(cond, meta))
    out = RecordAnalysis(name, source, meta, cond, est, diags, terms)
    if model:
        from .models import fit_force_law
        out.model_fit = fit_force_law(time_s, displacement_mm, force_kN, cond, model=model)
    return out


def quality_diagnostics(cond: Conditioned, meta: dict) -> dict:
    """The conditioning's QC notes as diagnostics (never nonlinearity flags).

    ``frequency_metadata`` (value: data minus metadata frequency, % of the metadata one),
    ``cycle_count`` (value: steady cycles kept; flagged below the reliable count),
    ``sampling`` (value: samples a drive cycle at the input rate) and ``metadata_estimated``
    (value: how many of frequency, amplitude, preload the metadata lacked and the data gave).
    """
    notes = {code: msg for code, _, msg in cond.qc}
    out = {}
    fm = cond.metadata_frequency_hz
    if fm:
        rel = 100 * (cond.frequency_hz - fm) / fm
        out["frequency_metadata"] = Diagnostic(
            "frequency_metadata", float(rel), "pct", "frequency_mismatch" in notes,
            notes.get("frequency_mismatch",
                      f"drive frequency {cond.frequency_hz:.6g} Hz from the data, "
                      f"{rel:+.2f} % from the metadata's {fm:.6g} Hz"))
    n = cond.n_cycles
    ramps = (f"{cond.dropped_cycles.get('ramp_up', 0)} ramp-up/rest and "
             f"{cond.dropped_cycles.get('ramp_down', 0)} ramp-down cycles excluded")
    out["cycle_count"] = Diagnostic(
        "cycle_count", float(n), "cycles", "few_cycles" in notes,
        (notes["few_cycles"] if "few_cycles" in notes else f"{n} whole steady cycles")
        + f"; {ramps}")
    spc = cond.sample_rate_hz * cond.decimation / cond.frequency_hz
    out["sampling"] = Diagnostic(
        "sampling", float(spc), "samples_per_cycle", "few_samples_per_cycle" in notes,
        notes.get("few_samples_per_cycle", f"{spc:.4g} samples a drive cycle"))
    missing = [k for k in ("frequency_hz", "amplitude_mm", "preload_kn")
               if _meta_float(meta, k, "record") is None]
    if missing:
        est = {"frequency_hz": f"{cond.frequency_hz:.6g} Hz",
               "amplitude_mm": f"{cond.amplitude_mm:.5g} mm",
               "preload_kn": f"{cond.mean_force_kN:.5g} kN (mean force)"}
        out["metadata_estimated"] = Diagnostic(
            "metadata_estimated", float(len(missing)), "count", False,
            "metadata lack " + ", ".join(missing) + "; estimated from the data: "
            + ", ".join(f"{k} = {est[k]}" for k in missing))
    return out


def analyze_record(record, **kwargs) -> RecordAnalysis:
    """Analyse one `labdata.records.ActuatorRecord` (keyword arguments as `analyze_arrays`)."""
    data = record.data
    name = record.name
    missing = [c for c in ("time_s", "displacement_mm", "force_kN") if c not in data.columns]
    if missing:
        raise InputError(f"{record.source}: actuator record lacks column(s) "
                         f"{', '.join(missing)} (has {', '.join(map(str, data.columns))})")
    vel = data["velocity_mm_s"].to_numpy(float) if "velocity_mm_s" in data.columns else None
    return analyze_arrays(data["time_s"].to_numpy(float), data["displacement_mm"].to_numpy(float),
                          data["force_kN"].to_numpy(float), velocity_mm_s=vel, meta=record.meta,
                          name=name, source=record.source, **kwargs)


def analyze_records(records, **kwargs) -> tuple[list[RecordAnalysis], list[tuple[str, str]]]:
    """Analyse many records; a record that cannot be analysed is reported, not dropped.

    Returns
    -------
    analyses : list of RecordAnalysis
    failures : list of (str, str)
        ``(source or name, message)`` of each record that raised a `BitrockError`.
    """
    analyses, failures = [], []
    for rec in records:
        try:
            analyses.append(analyze_record(rec, **kwargs))
        except BitrockError as exc:
            failures.append((rec.source if rec.source != "<memory>" else rec.name, str(exc)))
    return analyses, failures


def results_table(analyses) -> pd.DataFrame:
    """One row per analysed record (see `RecordAnalysis.row`)."""
    return pd.DataFrame([a.row() for a in analyses])
