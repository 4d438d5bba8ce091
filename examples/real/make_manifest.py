"""Write MANIFEST.json of the shipped real sample set (run from the repository root).

    python examples/real/make_manifest.py [../shared/real]

Every data file and licence under examples/real (except profiles/, this script, the
READMEs and the manifest) is listed with its source repository, commit, path in the
source and licence -- taken from the corpus's own MANIFEST.json -- and the SHA-256 and
size of the shipped copy. The bitrock-format.toml and ATTRIBUTION.md files are the project's (BSD-3-Clause).
``tests/reports/test_real_samples.py`` checks the shipped files against this manifest.
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SKIP = {"MANIFEST.json", "make_manifest.py", "README.md"}
OURS = {"bitrock-format.toml": "format profile written for this folder (a copy of "
                               "profiles/*.toml)",
        "ATTRIBUTION.md": "where the data come from and under which licence (bitrock's text)"}


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def main(corpus: str = "../shared/real") -> int:
    src = {f["file"]: f for f in json.loads(
        (Path(corpus) / "MANIFEST.json").read_text(encoding="utf-8"))["files"]}
    rows = []
    for p in sorted(q for q in HERE.rglob("*") if q.is_file()):
        rel = p.relative_to(HERE).as_posix()
        if p.name in SKIP or rel.startswith("profiles/") or "__pycache__" in rel:
            continue
        row = {"file": rel, "sha256": sha256(p), "bytes": p.stat().st_size}
        if p.name in OURS:
            row.update(repository="bitrock", commit=None, path=rel, licence="BSD-3-Clause",
                       note=OURS[p.name])
        else:
            s = src[rel]  # a file not in the corpus manifest is an error
            repo, _, commit = s["source"].partition("@")
            row.update(repository=repo, commit=commit, path=s["path"], licence=s["licence"])
            if s.get("note"):
                row["note"] = s["note"]
            if s["sha256"] != row["sha256"]:
                raise SystemExit(f"{rel}: differs from the corpus copy (sha256)")
        rows.append(row)
    doc = {"description": "bitrock's small real sample set: a few MIT-licensed files of "
                          "the measured corpus, copied unchanged",
           "corpus_manifest": "../shared/real/MANIFEST.json", "files": rows}
    (HERE / "MANIFEST.json").write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"{len(rows)} files, {sum(r['bytes'] for r in rows)} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
