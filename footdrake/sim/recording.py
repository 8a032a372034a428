"""Meshcat recordings saved as self-contained HTML (Meshcat.StaticHtml)."""

from __future__ import annotations

from footdrake.io import atomic_write_text


def new_meshcat():
    """A headless Meshcat server on any free port."""
    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.port = 0
    return Meshcat(params)


def save_html(meshcat, path: str) -> None:
    """Writes the Meshcat scene (with its published animation) as one offline HTML file."""
    atomic_write_text(path, meshcat.StaticHtml())
