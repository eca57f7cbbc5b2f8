"""Why a surveillance spec is unrealizable, on the map (``synth explain``, docs/refinement.md)."""
