"""The shipped missions, installed as ``groundstation.missions`` (package data read through
``groundstation.resources``; no code here)."""
