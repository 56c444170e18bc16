"""Simulated flight: the runner behind ``groundstation sim``, the ``groundstation sitl`` service
around the software vehicle model, and the metrics both report."""
