"""The shipped vehicle-pair configs and controller presets, installed as ``groundstation.configs``
(package data read through ``groundstation.resources``; no code here)."""
