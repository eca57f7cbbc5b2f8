"""Sweeps: the questions of a verification engineer over many specs, maps and parameters, each
point one task on Dask distributed (``synth sweep``, docs/sweeps.md).

On which maps, at which k, block size, partition and speeds is a surveillance requirement
realizable, how conservative is the abstraction, how much does the patrol see: the games of
Bharadwaj, Ly, Wu, Tsai, Topcu, "Strategy Synthesis for Surveillance-Evasion Games with
Learning-Enabled Visibility Optimization", IEEE CDC 2019 (the belief game of section II, the
spatial abstraction of section VI, the patrol of section V), solved point by point.

* :mod:`synth.sweep.sweepfile` -- the sweep file (TOML) and its one-line errors;
* :mod:`synth.sweep.params` -- the grid's keys and how a point's values override a parsed spec;
* :mod:`synth.sweep.points` -- the points and the digests that make a rerun skip finished ones;
* :mod:`synth.sweep.stages` -- one point as one task, through the stages' own library code;
* :mod:`synth.sweep.engine` -- Dask distributed: a local cluster or a scheduler, per-task time
  and memory limits, one retry;
* :mod:`synth.sweep.results` -- the append-only result log;
* :mod:`synth.sweep.table`, :mod:`synth.sweep.pictures` -- the results table and the pictures;
* :mod:`synth.sweep.run` -- a whole sweep.
"""
