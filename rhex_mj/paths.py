"""Where the data files live, in a checkout and in an installed wheel alike.

A checkout keeps ``assets/`` and ``missions/`` beside the package; a wheel carries them inside it
under ``rhex_mj/data/`` (``rhex_mj/missions`` is the missions layer's code). Nothing else in the
code assumes either layout.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    inside = PACKAGE_DIR / "data" / name
    return inside if inside.is_dir() else PACKAGE_DIR.parent / name


ASSETS_DIR = _data_dir("assets")
MISSIONS_DIR = _data_dir("missions")
ROBOT_XML = ASSETS_DIR / "rhex.xml"
SCENE_XML = ASSETS_DIR / "scene.xml"
CATALOG_DIR = PACKAGE_DIR / "hardware" / "catalog"
RENDERS_DIR = Path("renders")  # outputs go under the user's working folder
