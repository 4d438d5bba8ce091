"""Provenance of a report: software versions, configuration, seeds, input hashes, command line.

Everything needed to regenerate the same report: run the same command with the same
configuration on files with the same SHA-256, with the same package versions.
"""
from __future__ import annotations

import hashlib
import platform
import shlex
import sys
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["PACKAGES", "sha256_file", "input_hashes", "package_versions", "collect_provenance"]

# packages whose version can change a number in the report
PACKAGES = ("bitrock", "numpy", "scipy", "pandas", "statsmodels", "obspy", "numba",
            "matplotlib", "lasio", "npTDMS", "openpyxl", "odfpy", "vallenae", "h5py", "patsy",
            "tqdm")


def sha256_file(path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def input_hashes(folder) -> list[dict]:
    """``path`` (relative, POSIX), ``bytes`` and ``sha256`` of every file under ``folder``,
    sorted by path (records, side-cars, the manifest and files that failed to load alike)."""
    root = Path(folder)
    out = []
    for p in sorted(q for q in root.rglob("*") if q.is_file()):
        out.append({"path": p.relative_to(root).as_posix(), "bytes": p.stat().st_size,
                    "sha256": sha256_file(p)})
    return out


def package_versions() -> dict:
    """Python and `PACKAGES` versions (None for a package that is not installed)."""
    from importlib import metadata
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def collect_provenance(campaign_dir, config: dict, *, config_path=None, argv=None,
                       manifest=None, dem_table=None) -> dict:
    """The provenance record written to ``provenance.json``.

    Parameters
    ----------
    campaign_dir : path
        The campaign folder.
    config : dict
        The configuration used (defaults filled in).
    config_path : path, optional
        The configuration file (its SHA-256 is recorded).
    argv : list of str, optional
        The command line; default ``sys.argv``.
    manifest : dict, optional
        A virtual-lab manifest: its seed, size, effects and generator versions are copied.
    dem_table : dict, optional
        The DEM table the DEM section used (``path``, ``sha256``, ``bytes``, ``shipped``):
        an input outside the campaign folder, so hashed here too.

    Returns
    -------
    dict
        ``created_utc`` (the only time stamp; tables carry none), ``command_line``,
        ``campaign``, ``platform``, ``versions``, ``config``, ``config_file``
        (``path``, ``sha256``), ``seeds`` (from the manifest, or null), ``inputs``,
        ``dem_table`` (or null).
    """
    argv = list(sys.argv if argv is None else argv)
    prov = {
        "created_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command_line": shlex.join(argv),
        "campaign": str(Path(campaign_dir).resolve()),
        "platform": platform.platform(),
        "versions": package_versions(),
        "config": config,
        "config_file": None,
        "seeds": None,
        "inputs": input_hashes(campaign_dir),
        "dem_table": dict(dem_table) if dem_table else None,
    }
    if config_path is not None:
        prov["config_file"] = {"path": str(Path(config_path).resolve()),
                               "sha256": sha256_file(config_path)}
    if manifest:
        prov["seeds"] = {"campaign_seed": manifest.get("seed"), "size": manifest.get("size"),
                         "effects": manifest.get("effects"),
                         "streams": manifest.get("streams"),
                         "generator": manifest.get("generator"),
                         "generator_versions": manifest.get("versions")}
    return prov
