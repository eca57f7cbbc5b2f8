"""Saved certificates: written beside check.json, re-checked later without solving anything.

``certificate/manifest.json`` names the spec and map (path and SHA-256), the provenance of the
check that wrote it, and per certified claim the conjuncts it covers (their kinds and label
names), the file of its W and of each goal layer (DDDMP, one root each, over the concrete
game's unprimed bits), and the number of states.  :func:`synth.check.verify.verify`
(``synth check --verify DIR``) rebuilds the concrete game's relations from the spec
(compiling, not solving), loads the saved sets into that manager and runs
:func:`synth.check.certificate.check_certificate` on each.
The inputs must be the ones the manifest names: a spec, map or certificate file whose digest
differs from the manifest's is refused (exit 2) before anything is loaded.
"""

from __future__ import annotations

import json
from pathlib import Path

FORMAT = "synth-certificate/1"


def save(ctx, folder: Path) -> Path | None:
    """Write every certificate of the check ``ctx`` that held into ``folder/certificate/``;
    returns the manifest's path (None when no certificate held)."""
    from synth.check.provenance import file_digest, provenance

    held = [(name, pb) for name, pb in ctx.certificates.items() if pb.check.held]
    if not held:
        return None
    out = folder / "certificate"
    out.mkdir(parents=True, exist_ok=True)
    bdd = ctx.concrete_bdds().rel.bdd
    entries = []
    for i, (name, pb) in enumerate(held):
        w_file = f"c{i}.W.dddmp"
        bdd.dump(str(out / w_file), [pb.winning])
        digests = {w_file: file_digest(out / w_file)}
        layer_files = []
        for j, ls in enumerate(pb.layers):
            files = []
            for r, layer in enumerate(ls, start=1):
                f = f"c{i}.goal{j + 1}.L{r}.dddmp"
                bdd.dump(str(out / f), [layer])
                digests[f] = file_digest(out / f)
                files.append(f)
            layer_files.append(files)
        entries.append({"objective": name,
                        "conjuncts": [{"kind": c.kind, "name": c.name} for c in pb.parts],
                        "winning": w_file, "layers": layer_files, "sha256": digests,
                        "conditions": pb.check.checked})
    prov = provenance(ctx.problem)
    manifest = {"format": FORMAT, "game": "concrete", "inputs": prov["inputs"],
                "provenance": prov, "certificates": entries}
    path = out / "manifest.json"
    path.write_text(json.dumps(manifest, indent=1) + "\n")
    return path
