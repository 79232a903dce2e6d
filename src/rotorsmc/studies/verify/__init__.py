"""The RC's certificate checked on flights (``rotorsmc verify``; docs/verify.md): the map
is in :mod:`rotorsmc.studies`."""
