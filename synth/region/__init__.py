"""See the package docstring of :mod:`synth`."""
