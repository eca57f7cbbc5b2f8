"""``synth check --verify DIR``: saved certificates (:mod:`synth.check.saved`) re-checked
against the spec they name, solving nothing: the concrete game's relations are rebuilt from the
spec, the saved sets loaded into that manager, and each certificate checked
(:func:`synth.check.certificate.check_certificate`)."""

from __future__ import annotations

import json
from pathlib import Path

from synth.check.certificate import Certificate, check_certificate
from synth.check.claims import CERTIFIED, ClaimResult
from synth.check.saved import FORMAT
from synth.errors import SynthError


def verify(folder: str | Path, log=None) -> dict:
    """Re-check the certificates saved in ``folder`` (the folder holding ``certificate/``, or
    ``certificate/`` itself) against the spec they name; returns the claims as JSON."""
    import time

    from synth.check.policy import CheckOptions, _Context
    from synth.check.provenance import file_digest, inputs
    from synth.compile.problem import load_problem

    t0 = time.perf_counter()
    folder = Path(folder)
    cert_dir = folder if (folder / "manifest.json").exists() else folder / "certificate"
    path = cert_dir / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise SynthError("no saved certificate here (certificate/manifest.json)",
                         file=str(folder)) from None
    except (OSError, ValueError) as exc:
        raise SynthError(f"unreadable certificate manifest: {exc}", file=str(path)) from None
    if manifest.get("format") != FORMAT:
        raise SynthError(f"not a certificate manifest of format {FORMAT}", file=str(path))
    saved = manifest["inputs"]
    problem = load_problem(saved["spec"]["path"])
    now = inputs(problem)  # the same digests, of the files as they are now
    for role, entry in saved.items():  # the spec, its map, block, region and unit images ...
        if now.get(role, {}).get("sha256") != entry["sha256"]:
            raise SynthError(f"the {role} changed since the certificate was saved (its "
                             "SHA-256 differs)", file=entry["path"])
    say = log or (lambda msg: None)
    ctx = _Context(problem, None, CheckOptions(), say, None)  # type: ignore[arg-type]
    bdds = ctx.concrete_bdds()
    bdd = bdds.rel.bdd
    claims = []
    for entry in manifest["certificates"]:
        t1 = time.perf_counter()
        safety = [c["name"] for c in entry["conjuncts"] if c["kind"] == "G"]
        goals = [c["name"] for c in entry["conjuncts"] if c["kind"] == "GF"]

        def load(f: str, entry: dict = entry):
            # CUDD's loader crashes on a malformed file: only the files the manifest names,
            # with the digests it records, are loaded
            if file_digest(cert_dir / f) != entry.get("sha256", {}).get(f):
                raise SynthError("a certificate file changed since it was saved (its SHA-256 "
                                 "differs from the manifest's)", file=str(cert_dir / f))
            roots = bdd.load(str(cert_dir / f))
            return roots[0] if isinstance(roots, list) else next(iter(roots.values()))

        C = load(entry["winning"])
        layers = [[load(f) for f in files] for files in entry["layers"]]
        game = bdds.game(safety, goals)
        chk = check_certificate(game, Certificate(C, safe=bdds.safe(safety), layers=layers),
                                initial="none", log=say)
        res = ClaimResult(f"saved certificate: {entry['objective']}", CERTIFIED,
                          held=chk.held, method="saved certificate re-checked on the "
                          "concrete game's BDDs", violations=0 if chk.held else 1,
                          details={"conditions": chk.checked, "failed": chk.failed,
                                   "state": chk.state, "move": chk.move},
                          seconds=time.perf_counter() - t1)
        claims.append(res.to_json())
    return {"verified": all(c["held"] for c in claims), "claims": claims,
            "manifest": str(path), "seconds": time.perf_counter() - t0}
