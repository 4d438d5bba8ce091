"""Readers and writers of the lab's files: one module per format.

- `labdata.io.textformat` -- ``# key: value`` metadata + CSV, every kind (also ``;``,
  tab and whitespace separators, comma decimals, BOM, CRLF);
- `labdata.io.lvm` -- LabVIEW Measurement files (actuator);
- `labdata.io.tdms` -- NI TDMS via npTDMS (actuator);
- `labdata.io.las` -- LAS 2.0 via lasio (drill-off logs);
- `labdata.io.excel` -- Excel sheets via openpyxl, ODS via pandas/odf (sieve results,
  several samples per workbook: `read_sieve_workbook`);
- `labdata.io.miniseed` -- AE hits, any obspy format except PICKLE, + JSON side-car;
- `labdata.io.matlab` -- MATLAB ``.mat`` v5 (scipy.io.loadmat) and v7.3 (h5py);
- `labdata.io.profile` -- format profiles (``bitrock-format.toml``, ``--format FILE``):
  column maps for headerless or foreign-named files, metadata from file names.

Every reader returns a typed record (`labdata.records`) with canonical columns and
units, typed metadata, provenance and QC flags (`labdata.qc.check`, skipped with
``qc=False``). Bad input raises `labdata.errors.FormatError` naming the file, the line
or channel and the problem; an unknown or wrong unit raises `UnitFormatError`, which
is both a `FormatError` and a `labdata.errors.UnitError`.

Rules shared by all formats (`labdata.io.assemble`, `labdata.io.naming`):

- **Units.** ``<quantity>_<unit>`` names with any unit of the right dimension are
  converted to the canonical column (``force_lbf`` -> ``force_kN``, ``wob_kg`` (kgf) ->
  ``wob_kN``) and metadata key (``preload_lbf`` -> ``preload_kn``). A name that starts
  with one of the kind's own quantities but has no valid unit (``force_lbs``) is refused.
- **Extra columns** are kept: of a known quantity (``temperature_F``) converted to its
  canonical unit (``temperature_C``); otherwise (``strain_gauge_V``, ``note``) kept as
  read, numeric when every cell is a number, text otherwise.
- **Extra metadata** are kept, typed (int, float, bool, None, str; JSON lists/objects);
  quantities are floats in canonical units; ``rings`` and ``cutters`` must be integers.
- **Missing values** (empty fields) are NaN, never dropped; QC flags them.
- **Consistency.** ``sample_rate_hz`` must agree with the time column within 1 %.
- **Format profiles** (`labdata.io.profile`): a file that does not name its columns is
  read through ``bitrock-format.toml`` (beside it or in a folder above), ``--format
  FILE`` on the command line or ``profile=``; what it leaves unsaid is derived from the
  data where possible (``sample_rate_hz``) or left unknown with a QC note.
- **Provenance** (``record.provenance``): ``sha256``, ``format``, ``loader`` (version),
  ``original_columns``, ``original_units``, ``column_map``, ``meta_map``, ``bytes``, plus
  format details (``lvm_header``, ``tdms_group``, ``las_well``, ``sheet``, ``sidecar``...).

Writers take ``units`` (quantity -> unit, e.g. ``{"wob": "kg"}``) to write files in a
real lab's units; reading converts back.
"""
from .assemble import LOADER_VERSION, UnitFormatError
from .excel import read_sieve_workbook, read_sieve_xlsx, write_sieve_xlsx
from .las import read_las, write_las
from .lvm import read_lvm, write_lvm
from .matlab import read_mat
from .profile import FormatProfile, load_profile, use_profile
from .readers import detect_kind, load, read_actuator, read_ae, read_drilloff, read_sieve
from .tdms import read_tdms, write_tdms
from .textformat import read_text, write_text
from .writers import write_actuator, write_ae, write_drilloff, write_sieve

__all__ = ["read_actuator", "read_drilloff", "read_sieve", "read_ae", "load", "detect_kind",
           "write_actuator", "write_drilloff", "write_sieve", "write_ae", "read_text",
           "write_text", "read_lvm", "write_lvm", "read_tdms", "write_tdms", "read_las",
           "write_las", "read_sieve_xlsx", "read_sieve_workbook", "write_sieve_xlsx",
           "LOADER_VERSION", "UnitFormatError", "read_mat", "load_profile", "use_profile",
           "FormatProfile"]
