"""ASAM OpenSCENARIO 1.x files (and their OpenDRIVE roads) as scenario suites.

``load_openscenario("suite.xosc")`` reads a scenario file or a ``ParameterValueDistribution`` over one and
returns the :class:`envs.suite.Suite` of its scenarios; :func:`openscenario_yaml` writes the same suite as a
YAML suite file, which loads into the very same scenarios (content hash for content hash). Modules:

* :mod:`envs.openscenario.xmlsafe` — the XML reader (expat; DTDs and entities refused);
* :mod:`envs.openscenario.expr` — ``$name`` references and ``${...}`` expressions (recursive descent, no eval);
* :mod:`envs.openscenario.params` — parameter declarations, constraints, catalogs, the resolved tree;
* :mod:`envs.openscenario.distribution` — deterministic parameter distributions;
* :mod:`envs.openscenario.opendrive` — a straight OpenDRIVE road → our ``highway`` road;
* :mod:`envs.openscenario.importer` — entities, Init and storyboard → scenario entries;
* :mod:`envs.openscenario.ncap` — which Euro NCAP test a scenario is (family, KPI).

Every problem is an :class:`envs.errors.InputError`: ``FILE: element/path (line N): what is missing``.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from envs.openscenario.importer import import_suite_data

SUFFIXES = (".xosc",)
"""File name endings read as OpenSCENARIO."""


def is_openscenario(path: str | Path) -> bool:
    """Whether a suite path names an OpenSCENARIO file (by its suffix)."""
    return Path(path).suffix.lower() in SUFFIXES


def is_catalog_file(path: str | Path) -> bool:
    """Whether an OpenSCENARIO file is a catalog (vehicles, maneuvers, trajectories ...: read through a scenario's
    ``CatalogLocations``, not a suite); a file that does not parse is not one (loading it reports why)."""
    from envs.errors import InputError
    from envs.openscenario.xmlsafe import parse_xml

    try:
        return parse_xml(Path(path), "OpenSCENARIO").child("Catalog") is not None
    except InputError:
        return False


def load_openscenario(path: str | Path, ego: str | None = None):
    """The :class:`envs.suite.Suite` of an OpenSCENARIO scenario or distribution file.

    :param ego: name of the ego entity (default: the entity named ``Ego``, any case)
    """
    from envs.suite import parse_suite  # envs.suite imports this package for .xosc files: circular at the top

    path = Path(path)
    return parse_suite(import_suite_data(path, ego), str(path), path)


def openscenario_yaml(path: str | Path, ego: str | None = None) -> str:
    """The YAML suite file equivalent to an OpenSCENARIO file (validated: it raises what loading it raises)."""
    path = Path(path)
    data = import_suite_data(path, ego)
    from envs.suite import parse_suite  # envs.suite imports this package for .xosc files: circular at the top

    parse_suite(data, str(path), path)
    header = (f"# Imported from {path.name} by `testbed scenarios import`: the scenarios of the OpenSCENARIO file\n"
              "# in the testbed's suite format (edit freely; the mapping is described in README.md).\n")
    return header + yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=120)


__all__ = ["SUFFIXES", "is_catalog_file", "is_openscenario", "load_openscenario", "openscenario_yaml"]
