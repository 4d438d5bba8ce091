"""Regenerate ``data/engine_reference.npz``: ``python tests/dem/make_engine_reference.py``
runs the cases on the ``dem`` that Python imports and records the commit of the tree
it was imported from. The stored file was made with the engine before issue 26:
``git worktree add /tmp/orig 8e7e87a`` and ``PYTHONPATH=/tmp/orig python
tests/dem/make_engine_reference.py``."""
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from engine_reference_cases import CASES, run_case  # noqa: E402

import dem  # noqa: E402

commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                        cwd=Path(dem.__file__).parent).stdout.strip()
out = {"source_commit": np.array(commit)}
for name in CASES:
    r = run_case(name)
    for k, v in r.items():
        out[f"{name}/{k}"] = v
    print(name, "broken", int(r["n_broken"]), "rebuilds", int(r["n_rebuilds"]))
np.savez_compressed(HERE / "data" / "engine_reference.npz", **out)
