"""The slugs formats (Ehlers and Raman, "Slugs: Extensible GR(1) Synthesis", CAV 2016; DESIGN.md
section 4): everything that reads or writes them, independent of any game.

* :mod:`synth.slugs.intvar` -- integer variables: bits, names, range constraints;
* :mod:`synth.slugs.slugsin` -- the ``.slugsin`` parser (a formula DAG);
* :mod:`synth.slugs.structured` -- our ``.structuredslugs`` -> ``.slugsin`` translator;
* :mod:`synth.slugs.dddmp` -- DDDMP-2.0 text files into dd.cudd, safely;
* :mod:`synth.slugs.decode` -- a winning region's BDD decoded to a matrix over two integers.
"""
