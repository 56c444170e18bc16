"""groundstation: two quadrotors carrying one cable-suspended bar.

Layers (never import upward): ``groundstation.core`` (pure numpy control math) ->
``groundstation.mission`` (payload trajectories) -> ``sitl`` (software vehicle model) ->
simulation / MAVLink runtime -> CLI and dashboard.
"""

__version__ = "0.1.0"
