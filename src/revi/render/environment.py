"""The environment map both sides light with (image-based lighting, as glTF viewers do):
a generated sky over a ground, or the user's equirectangular image, as a cube map.

A metal (metallic 1) has no diffuse colour: lit by point and sun lights alone it is black
except for a highlight. With an environment, metals reflect it and every material gets
its diffuse irradiance. The server and the client build the same map from the scene's
`Environment`, so their layers compose into the full render as before.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from revi.scene.errors import SceneError
from revi.scene.spec import SKY, Environment

CUBE_SIZE = 64  # texels a face: the map is blurred by roughness anyway
MAP_SUFFIXES = (".png", ".jpg", ".jpeg")


def face_directions(size: int) -> np.ndarray:
    """World directions (6, size, size, 3) of each texel of the cube faces +X, -X, +Y,
    -Y, +Z, -Z, rows from the top, as a GPU samples them; pygfx looks a direction up
    with x negated, so the faces here are filled for that lookup."""
    c = (np.arange(size) + 0.5) / size * 2 - 1
    sc, tc = np.meshgrid(c, c)  # sc along a row, tc down the rows
    one = np.ones_like(sc)
    faces = [
        (one, -tc, -sc),
        (-one, -tc, sc),
        (sc, one, tc),
        (sc, -one, -tc),
        (sc, -tc, one),
        (-sc, -tc, -one),
    ]
    d = np.stack([np.stack(f, axis=-1) for f in faces])
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    d[..., 0] *= -1  # the shader samples (-x, y, z)
    return d


def sky_colour(env: Environment, d: np.ndarray) -> np.ndarray:
    """sRGB colours (..., 3) in [0, 1] of the generated environment in directions `d`: a
    sky from a pale horizon up to `sky_color`, over a flat `ground_color`."""
    sky = np.asarray(env.sky_color)
    horizon = 0.5 * (sky + 1.0)
    up = np.clip(d[..., 1:2], 0.0, 1.0) ** 0.5
    above = horizon * (1 - up) + sky * up
    below = np.broadcast_to(np.asarray(env.ground_color), above.shape)
    return np.where(d[..., 1:2] >= 0, above, below)


def equirect_colour(image: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Colours (..., 3) of an equirectangular image (H, W, 3, in [0, 1]) in directions
    `d`: longitude along its width (-Z at the centre, as glTF viewers lay it out),
    latitude down its height."""
    h, w = image.shape[:2]
    lon = np.arctan2(d[..., 0], -d[..., 2])
    lat = np.arcsin(np.clip(d[..., 1], -1, 1))
    x = ((lon / (2 * np.pi) + 0.5) * w).astype(int) % w
    y = np.clip(((0.5 - lat / np.pi) * h).astype(int), 0, h - 1)
    return image[y, x]


def read_map(path: Path) -> np.ndarray:
    """An equirectangular PNG or JPEG, as floats (H, W, 3) in [0, 1] (sRGB)."""
    if path.suffix.lower() not in MAP_SUFFIXES:
        raise SceneError(
            f"environment map {path.name}: give a {', '.join(MAP_SUFFIXES)} equirectangular "
            "image (an .hdr can be converted to PNG by any image tool)"
        )
    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"), np.float64) / 255.0
    except OSError as exc:
        raise SceneError(f"environment map {path.name}: not a readable image ({exc})") from None


def cube_faces(env: Environment, folder: Path | None = None, size: int = CUBE_SIZE):
    """The environment's cube map (6, size, size, 4) uint8 sRGB, or None without one."""
    if env.ibl is None:
        return None
    d = face_directions(size)
    if env.ibl == SKY:
        rgb = sky_colour(env, d)
    else:
        rgb = equirect_colour(read_map((folder or Path(".")) / env.ibl), d)
    rgba = np.concatenate([rgb, np.ones(rgb.shape[:-1] + (1,))], axis=-1)
    return np.ascontiguousarray(np.round(255 * np.clip(rgba, 0, 1)).astype(np.uint8))


def equirect(env: Environment, folder: Path | None = None, width: int = 256) -> np.ndarray | None:
    """The same environment as an equirectangular image (width/2, width, 3) uint8 sRGB,
    for renderers that take one (Blender's world), or None without one. Its longitude
    runs as `equirect_colour` reads a user's map, so a user's map comes back as given."""
    if env.ibl is None:
        return None
    h = width // 2
    lon = ((np.arange(width) + 0.5) / width - 0.5) * 2 * np.pi
    lat = (0.5 - (np.arange(h) + 0.5) / h) * np.pi
    lon, lat = np.meshgrid(lon, lat)
    d = np.stack([np.sin(lon) * np.cos(lat), np.sin(lat), -np.cos(lon) * np.cos(lat)], -1)
    if env.ibl == SKY:
        rgb = sky_colour(env, d)
    else:
        rgb = equirect_colour(read_map((folder or Path(".")) / env.ibl), d)
    return np.round(255 * np.clip(rgb, 0, 1)).astype(np.uint8)
