"""Live play in the browser (``synth play``): a person moves the target by the arrow keys while the
planner patrols under the surveillance guard (paper section VII-A).  ``session.py`` holds the game,
``server.py`` serves it with the page in ``static/``."""
