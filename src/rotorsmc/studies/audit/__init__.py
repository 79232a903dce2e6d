"""The reproduction audit of Table 3 (``rotorsmc audit paper``): the map is in
:mod:`rotorsmc.studies`."""
