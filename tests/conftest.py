"""Test-session set-up: the tests folder on the import path (``support``, ``oracles``), a fresh
arena cache per session, and the hypothesis profile.

Layers (gr1c's ``make check``): ``unit/`` (one module at a time), ``semantics/`` (hypothesis
properties: random maps and specs across backends), ``expected/`` (the slugs corpus and
hand-solved games), ``flawed/`` (bad input as data files with the expected message), ``cli/``
(the command line end to end).
"""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path

from hypothesis import settings

sys.path.insert(0, str(Path(__file__).resolve().parent))

# the arena cache (synth/model/cache.py) lives in a fresh folder per test session, removed after
if "SYNTH_CACHE" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="synth-cache-")
    os.environ["SYNTH_CACHE"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)

settings.register_profile("ci", deadline=None, max_examples=40, derandomize=True)
settings.load_profile("ci")
