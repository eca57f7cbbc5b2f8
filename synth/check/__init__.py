"""Checking as its own stage: claims, each checked exhaustively, sampled or not at all.

* :mod:`synth.check.claims` -- a claim's result (exhaustive, sampled, not checked) and the verdict;
* :mod:`synth.check.agreement` -- every slugs backend's W against the explicit solver's;
* :mod:`synth.check.objective` -- the objective's conjuncts and their labels on both sides;
* :mod:`synth.check.rules` -- the abstraction's rules (paper section VI) on the fine map;
* :mod:`synth.check.soundness` -- the abstraction theorem on the explicit concrete game;
* :mod:`synth.check.concrete_play` -- the same claim sampled along concrete plays;
* :mod:`synth.check.policy` -- which claims a problem has and which method checks each.
"""
