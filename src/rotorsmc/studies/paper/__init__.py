"""The paper's study of Section V (``rotorsmc study paper``): the map is in
:mod:`rotorsmc.studies`."""
