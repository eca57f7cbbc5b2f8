"""Provenance in check.json: the code, the solver binary, the libraries and the inputs' digests
(issue 25), each tied to what it names."""

from __future__ import annotations

import hashlib

from support import SPECS

from synth.check.provenance import file_digest, provenance, source_digest
from synth.compile.problem import load_problem
from synth.solve.slugs_backend import NATIVE_BINARY


def test_provenance_names_the_inputs_by_digest(tmp_path) -> None:
    problem = load_problem(SPECS / "tiny_room.surv")
    prov = provenance(problem)
    spec_text = (SPECS / "tiny_room.surv").read_text()
    assert prov["inputs"]["spec"]["sha256"] == hashlib.sha256(spec_text.encode()).hexdigest()
    m = prov["inputs"]["map"]
    assert m["sha256"] == hashlib.sha256(open(m["path"], "rb").read()).hexdigest()
    assert prov["code"]["source_sha256"] == source_digest()
    assert prov["solver"]["sha256"] == file_digest(NATIVE_BINARY)
    assert {"python", "numpy", "dd"} <= set(prov["libraries"])


def test_the_source_digest_changes_with_the_code(tmp_path, monkeypatch) -> None:
    import synth.check.provenance as prov

    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    monkeypatch.setattr(prov, "PACKAGE_ROOT", pkg)
    before = prov.source_digest()
    (pkg / "a.py").write_text("x = 2\n")
    assert prov.source_digest() != before
    assert file_digest(tmp_path / "missing") is None
