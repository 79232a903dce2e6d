"""Old name of :mod:`rotorsmc.rc_design` (the RC design pipeline), kept for existing scripts."""

from .rc_design import *  # noqa: F403
