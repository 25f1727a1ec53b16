"""The scene layer: assets from glTF 2.0 files, scenes, camera paths and per-frame state."""

from revi.scene.asset import ASSET_KINDS, Asset, ControlLayout, load_asset, save_asset
from revi.scene.errors import GltfError, SceneError

__all__ = [
    "ASSET_KINDS",
    "Asset",
    "ControlLayout",
    "GltfError",
    "SceneError",
    "load_asset",
    "save_asset",
]
