"""The data the workbench ships: ``maps/`` (JSON), ``scenarios/``, ``experiments/``,
``studies/`` and ``lessons/`` (TOML), ``trajectories/`` (CSV).

A package only so that the files travel with the code: a wheel installs them next to
``workbench``, and :func:`folder` finds them through the import system (importlib.resources)
in a wheel install, an editable install and a source checkout alike. No code lives here.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

FOLDERS = ("maps", "scenarios", "experiments", "studies", "lessons", "trajectories")


def folder(name: str) -> Path:
    """The installed folder ``name`` (one of :data:`FOLDERS`) as a file-system path.

    Raises
    ------
    ValueError
        For a name not in :data:`FOLDERS`.
    """
    if name not in FOLDERS:
        raise ValueError(f"{name!r} is not one of {', '.join(FOLDERS)}")
    # A package on the file system (wheels install unzipped) is a pathlib.Path here.
    return Path(str(files(__name__).joinpath(name)))
