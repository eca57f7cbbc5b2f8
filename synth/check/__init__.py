"""Checking as its own stage: backend agreement, soundness of the abstraction, the check policy.

* :mod:`synth.check.agreement` -- every slugs backend's W against the explicit solver's;
* :mod:`synth.check.soundness` -- the abstraction theorem, checked on the concrete game;
* :mod:`synth.check.concrete_play` -- the same claim along concrete plays (large maps);
* :mod:`synth.check.policy` -- which checks run, and the verdict they add up to.
"""
