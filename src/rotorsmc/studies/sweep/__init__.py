"""Sweeps of one base scenario (``rotorsmc sweep``; docs/sweeps.md): the map is in
:mod:`rotorsmc.studies`."""
