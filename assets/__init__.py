"""Shipped data: levels, textures, scene data. `ASSETS_DIR` is this folder."""

from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent
