"""Strategy synthesis for surveillance-evasion games (Bharadwaj, Ly, Wu, Tsai, Topcu, CDC 2019).

Layout follows the data flow (DESIGN.md section 8): ``synth.model`` (maps, visibility, the game IR),
``synth.compile`` (spec language and slugs lowerings), ``synth.solve`` (explicit solver and slugs
front ends), ``synth.region`` (winning-region queries, R*), ``synth.cli`` (composition).
"""

__version__ = "0.1.0"
