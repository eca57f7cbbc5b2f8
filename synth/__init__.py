"""Strategy synthesis for surveillance-evasion games (Bharadwaj, Ly, Wu, Tsai, Topcu, CDC 2019).

Layout follows the data flow (docs/architecture.md): ``synth.model`` (maps, visibility, the game
IR), ``synth.slugs`` (the slugs formats), ``synth.compile`` (spec language and lowerings),
``synth.solve`` (explicit solver, slugs front ends, one door per backend), ``synth.region``
(queries on W, R*), ``synth.check`` (agreement and soundness), ``synth.plan`` (the patrol),
``synth.render`` (pictures), ``synth.cli`` (the commands).
"""

__version__ = "0.1.0"
