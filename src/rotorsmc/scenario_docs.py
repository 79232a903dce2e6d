"""``python -m rotorsmc.scenario_docs > docs/scenarios.md``: the file formats, from the schema.

The schema (:mod:`rotorsmc.schema`) sits below the loaders that check files against it, so it
imports neither; this module, above both, hands it the loaders' modules.
"""

from __future__ import annotations

import sys

from . import scenario
from . import schema as _schema
from .studies.sweep import spec as sweep_spec


def scenario_schema() -> _schema.Schema:
    """The scenario file format."""
    return _schema.scenario_schema(scenario)


def sweep_schema() -> _schema.Schema:
    """The sweep file format."""
    return _schema.sweep_schema(sweep_spec, scenario)


def render() -> str:
    """The text of ``docs/scenarios.md``."""
    return _schema.render(scenario, sweep_spec)


def main() -> int:
    """Write ``docs/scenarios.md`` to stdout."""
    sys.stdout.write(render())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
