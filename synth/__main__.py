"""``python -m synth``: the command line (:func:`synth.cli.main`)."""

import sys

from synth.cli import main

sys.exit(main())
