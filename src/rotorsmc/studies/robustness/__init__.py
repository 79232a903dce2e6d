"""The robustness study (``rotorsmc study robustness``): the map is in :mod:`rotorsmc.studies`."""
