"""Procedural backgrounds: a room, a street, an arena (and a small stage for demos).

Each is many textured objects around a free play area (radius about 4 m at the origin),
so that, as in the paper's Fig. 1, the background is the costliest layer to render and to
encode. Objects sharing a material are merged into one primitive, as exporters do.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from revi.scene.kit.builder import DocumentBuilder, primitive
from revi.scene.kit.shapes import Piece, box, cylinder, disc, merge, sphere, tube
from revi.scene.kit.textures import TextureSet, crowd, fabric, facade, surface
from revi.scene.model import Document, Node


class _Layout:
    """Pieces grouped by material, turned into one mesh at the end."""

    def __init__(self, name: str, rng: np.random.Generator):
        self.name, self.rng = name, rng
        self.builder = DocumentBuilder()
        self.groups: dict[str, tuple[int, list[Piece]]] = {}

    def add(self, material: str, piece: Piece, textures: Callable[[], TextureSet] | None = None):
        if material not in self.groups:
            assert textures is not None, f"first use of {material} needs its textures"
            self.groups[material] = (self.builder.material(material, textures()), [])
        self.groups[material][1].append(piece)

    def document(self) -> Document:
        prims = [primitive(merge(pieces), m) for m, pieces in self.groups.values()]
        mesh = self.builder.mesh(self.name, prims)
        self.builder.node(Node(name=self.name, mesh=mesh))
        return self.builder.doc


def _colour(rng: np.random.Generator, lo: int = 40, hi: int = 220) -> tuple:
    return tuple(float(v) for v in rng.integers(lo, hi, size=3))


def _table(x: float, z: float, w: float, d: float, h: float) -> list[Piece]:
    top = box((x - w / 2, h - 0.04, z - d / 2), (x + w / 2, h, z + d / 2), uv_scale=1.0)
    legs = [
        box(
            (x + sx * (w / 2 - 0.05) - 0.03, 0, z + sz * (d / 2 - 0.05) - 0.03),
            (x + sx * (w / 2 - 0.05) + 0.03, h - 0.04, z + sz * (d / 2 - 0.05) + 0.03),
        )
        for sx in (-1, 1)
        for sz in (-1, 1)
    ]
    return [top, *legs]


def build_room(seed: int = 0) -> Document:
    """An indoor living room, 12 x 12 m: wood floor, papered walls, furniture, shelves of
    books, lamps, windows and pictures."""
    rng = np.random.default_rng(seed)
    lay = _Layout("room", rng)
    lay.add(
        "floor",
        box((-6, -0.1, -6), (6, 0, 6), uv_scale=0.5),
        lambda: surface(rng, 512, "wood", (150, 105, 70)),
    )
    wall_tex = lambda: surface(rng, 256, "plaster", _colour(rng, 150, 230))  # noqa: E731
    for lo, hi in (
        ((-6, 0, -6.2), (6, 3.2, -6)),
        ((-6.2, 0, -6), (-6, 3.2, 6)),
        ((6, 0, -6), (6.2, 3.2, 6)),
        ((-6, 0, 6), (6, 3.2, 6.2)),
    ):
        lay.add("walls", box(lo, hi, uv_scale=0.5), wall_tex)
    lay.add(
        "rug",
        box((-2.5, 0, -2), (2.5, 0.01, 2), uv_scale=0.4),
        lambda: fabric(rng, 256, _colour(rng), "checks"),
    )
    wood = lambda: surface(rng, 256, "wood", (110, 70, 40))  # noqa: E731
    for x, z in ((-4.2, -4.5), (4.2, -4.5), (-4.5, 3.8), (4.5, 3.8)):
        for piece in _table(x, z, 1.4, 0.8, 0.75):
            lay.add("tables", piece, wood)
        for dx in (-0.5, 0.5):  # two chairs per table
            for piece in _table(x + dx, z + 0.7, 0.42, 0.42, 0.45):
                lay.add("tables", piece, wood)
            lay.add("tables", box((x + dx - 0.21, 0.45, z + 0.89), (x + dx + 0.21, 0.95, z + 0.91)))
    sofa = lambda: fabric(rng, 256, _colour(rng), "plain")  # noqa: E731
    for x in (-2.0, 2.0):
        lay.add("sofas", box((x - 1.0, 0, -5.8), (x + 1.0, 0.45, -4.9), 2.0), sofa)
        lay.add("sofas", box((x - 1.0, 0.45, -5.8), (x + 1.0, 0.95, -5.55), 2.0))
        for ax in (-1.0, 0.85):
            lay.add("sofas", box((x + ax, 0.45, -5.8), (x + ax + 0.15, 0.7, -4.9), 2.0))
    for side in (-1, 1):  # bookshelves on the side walls, many books
        x0 = side * 5.95
        for level in range(5):
            y = 0.3 + level * 0.5
            lay.add(
                "shelves",
                box((min(x0, x0 - side * 0.35), y - 0.03, -3), (max(x0, x0 - side * 0.35), y, 3)),
                wood,
            )
            z = -2.95
            while z < 2.9:
                w, h = rng.uniform(0.03, 0.07), rng.uniform(0.25, 0.42)
                book = box(
                    (min(x0, x0 - side * 0.3), y, z), (max(x0, x0 - side * 0.3), y + h, z + w), 3.0
                )
                lay.add(
                    f"books{int(rng.integers(4))}",
                    book,
                    lambda: fabric(rng, 64, _colour(rng), "stripes"),
                )
                z += w + 0.005
    metal = lambda: surface(rng, 128, "metal", (200, 190, 160))  # noqa: E731
    for x, z in ((-5.4, -5.4), (5.4, -5.4), (-5.4, 5.4), (5.4, 5.4)):
        lay.add("lamps", tube((x, 0, z), (x, 1.6, z), (0.03, 0.03), 3, 12), metal)
        lay.add("lamps", tube((x, 1.5, z), (x, 1.9, z), (0.25, 0.12), 3, 24))
    for x in (-3.5, 0.0, 3.5):  # windows and pictures on the back and front walls
        lay.add("frames", box((x - 0.8, 1.0, -5.99), (x + 0.8, 2.4, -5.95)), wood)
        lay.add(
            "glass",
            box((x - 0.7, 1.1, -5.95), (x + 0.7, 2.3, -5.94)),
            lambda: surface(rng, 64, "plaster", (160, 200, 235)),
        )
        lay.add(
            "pictures",
            box((x - 0.5, 1.3, 5.94), (x + 0.5, 2.0, 5.99)),
            lambda: fabric(rng, 256, _colour(rng), "dots"),
        )
    return lay.document()


def _car(rng: np.random.Generator, x: float, z: float, lay: _Layout) -> None:
    paint = lambda: surface(rng, 128, "metal", _colour(rng))  # noqa: E731
    lay.add(
        f"car{int(rng.integers(3))}", box((x - 0.9, 0.3, z - 2.1), (x + 0.9, 0.95, z + 2.1)), paint
    )
    lay.add(
        "glass",
        box((x - 0.8, 0.95, z - 1.1), (x + 0.8, 1.45, z + 0.9)),
        lambda: surface(rng, 64, "metal", (60, 80, 100)),
    )
    for sx in (-1, 1):
        for sz in (-1.4, 1.4):
            wheel = tube(
                (x + sx * 0.95, 0.32, z + sz), (x + sx * 0.7, 0.32, z + sz), (0.32, 0.32), 3, 20
            )
            lay.add("tyres", wheel, lambda: surface(rng, 64, "asphalt", (30, 30, 30)))


def build_street(seed: int = 0) -> Document:
    """An outdoor street: asphalt and pavements, building fronts with windows, parked cars,
    street lamps, trees and benches."""
    rng = np.random.default_rng(seed)
    lay = _Layout("street", rng)
    lay.add(
        "asphalt",
        box((-5, -0.1, -30), (5, 0, 30), uv_scale=0.25),
        lambda: surface(rng, 512, "asphalt", (90, 90, 95)),
    )
    for side in (-1, 1):
        lo, hi = sorted((side * 5, side * 9))
        lay.add(
            "pavement",
            box((lo, -0.1, -30), (hi, 0.15, 30), uv_scale=0.5),
            lambda: surface(rng, 256, "tiles", (170, 165, 155)),
        )
        z = -30.0
        while z < 30:
            depth, height = rng.uniform(6, 12), rng.uniform(6, 22)
            x0 = side * 9
            lo, hi = sorted((x0, x0 + side * 8))
            floors = max(2, int(height / 3))
            lay.add(
                f"facade{int(rng.integers(4))}",
                box((lo, 0, z), (hi, height, z + depth), uv_scale=1 / 8),
                lambda floors=floors: facade(rng, 512, _colour(rng, 90, 220), floors),
            )
            z += depth + 0.2
        for k in range(6):
            zc = -25 + 10 * k
            lay.add(
                "lampposts",
                tube((side * 5.6, 0, zc), (side * 5.6, 4.5, zc), (0.07, 0.05), 3, 12),
                lambda: surface(rng, 128, "metal", (60, 65, 70)),
            )
            lay.add(
                "lampposts",
                box((side * 5.6 - 0.3, 4.4, zc - 0.15), (side * 5.6 + 0.3, 4.6, zc + 0.15)),
            )
            tz = zc + 5
            lay.add(
                "trunks",
                tube((side * 7.5, 0, tz), (side * 7.5, 2.5, tz), (0.15, 0.1), 4, 12),
                lambda: surface(rng, 128, "wood", (90, 60, 40)),
            )
            lay.add(
                "leaves",
                sphere((side * 7.5, 3.4, tz), np.array([1.4, 1.2, 1.4]), 16, 24),
                lambda: surface(rng, 256, "leaves", (60, 120, 50)),
            )
        for zc in (-18.0, -8.0, 12.0, 22.0):
            _car(rng, side * 3.6, zc, lay)
        for zc in (-12.0, 6.0):
            lay.add(
                "benches",
                box((side * 6.2 - 0.25, 0.15, zc - 1), (side * 6.2 + 0.25, 0.6, zc + 1), 2.0),
                lambda: surface(rng, 128, "wood", (120, 80, 50)),
            )
    return lay.document()


def build_arena(seed: int = 0) -> Document:
    """An arena: a sand floor inside a wall, tiered stands packed with spectators, pillars,
    banners and light towers."""
    rng = np.random.default_rng(seed)
    lay = _Layout("arena", rng)
    lay.add(
        "sand",
        disc((0, 0, 0), 14, 96, uv_scale=0.25),
        lambda: surface(rng, 512, "sand", (200, 170, 120)),
    )
    lay.add(
        "wall",
        cylinder((0, 0, 0), 14, 1.6, 96, inward=True, uv_scale=0.5),
        lambda: surface(rng, 256, "bricks", (150, 70, 50)),
    )
    for tier in range(5):
        r0 = 14.5 + tier * 1.6
        y0 = 1.6 + tier * 1.0
        n = 48
        for k in range(n):
            a0, a1 = 2 * np.pi * k / n, 2 * np.pi * (k + 1) / n
            am = (a0 + a1) / 2
            c, s = np.cos(am), np.sin(am)
            half = r0 * np.tan(np.pi / n)
            piece = box((-half, 0, 0), (half, 1.0, 1.6), uv_scale=0.5)
            rot = np.array([[-s, 0, c], [0, 1, 0], [c, 0, s]])  # faces the centre
            piece.positions = piece.positions @ rot.T + np.array([c * r0, y0 - 1.0, s * r0])
            piece.normals = piece.normals @ rot.T
            lay.add("stands", piece, lambda: crowd(rng, 512))
    _spectators(rng, lay, count=720)
    for k in range(12):
        a = 2 * np.pi * k / 12
        base = (14.2 * np.cos(a), 0, 14.2 * np.sin(a))
        lay.add(
            "pillars",
            tube(base, (base[0], 9, base[2]), (0.35, 0.3), 6, 16),
            lambda: surface(rng, 256, "metal", (170, 170, 180)),
        )
        top = np.array([13.4 * np.cos(a), 2.2, 13.4 * np.sin(a)])
        lay.add(
            f"banner{k % 3}",
            box(top - [0.6, 0, 0.6], top + [0.6, 2.5, 0.6], uv_scale=0.8),
            lambda: fabric(rng, 256, _colour(rng), "stripes"),
        )
    for k in range(4):
        a = 2 * np.pi * (k + 0.5) / 4
        x, z = 21 * np.cos(a), 21 * np.sin(a)
        lay.add(
            "towers",
            tube((x, 0, z), (x, 16, z), (0.5, 0.3), 8, 16),
            lambda: surface(rng, 128, "metal", (90, 90, 100)),
        )
        lay.add("towers", box((x - 1.5, 16, z - 0.3), (x + 1.5, 17.5, z + 0.3)))
    return lay.document()


def _spectators(rng: np.random.Generator, lay: _Layout, count: int) -> None:
    """Seated low-poly people on the first stand tiers: geometry, not just texture."""
    for k in range(count):
        tier = k % 3
        a = 2 * np.pi * rng.random()
        r = 14.9 + tier * 1.6 + rng.uniform(0, 0.6)
        y = 1.6 + tier * 1.0
        c, s = np.cos(a), np.sin(a)
        body = tube((r * c, y, r * s), (r * c, y + 0.5, r * s), (0.17, 0.14), 3, 6)
        head = sphere((r * c, y + 0.65, r * s), np.full(3, 0.11), 5, 6)
        lay.add(
            f"people{k % 4}", merge([body, head]), lambda: fabric(rng, 64, _colour(rng), "plain")
        )


def build_stage(seed: int = 0) -> Document:
    """A small stage (floor, three walls, crates): cheap, for demos and tests."""
    rng = np.random.default_rng(seed)
    lay = _Layout("stage", rng)
    lay.add(
        "floor",
        box((-8, -0.1, -8), (8, 0.0, 8), uv_scale=0.25),
        lambda: surface(rng, 128, "tiles", (150, 140, 120)),
    )
    walls = lambda: surface(rng, 128, "bricks", (170, 175, 190))  # noqa: E731
    for lo, hi in (
        ((-8, 0, -8.2), (8, 4, -8)),
        ((-8.2, 0, -8), (-8, 4, 8)),
        ((8, 0, -8), (8.2, 4, 8)),
    ):
        lay.add("walls", box(lo, hi, uv_scale=0.5), walls)
    for _ in range(6):
        x, z, s = rng.uniform(-6.5, 6.5), rng.uniform(-7, -2.5), rng.uniform(0.4, 1.0)
        lay.add(
            "crates",
            box((x - s / 2, 0, z - s / 2), (x + s / 2, s, z + s / 2)),
            lambda: surface(rng, 64, "wood", (160, 110, 60)),
        )
    return lay.document()


BACKGROUNDS: dict[str, Callable[[int], Document]] = {
    "room": build_room,
    "street": build_street,
    "arena": build_arena,
    "stage": build_stage,
}


def build_background(name: str, seed: int = 0) -> Document:
    if name not in BACKGROUNDS:
        raise ValueError(f"unknown kit background {name!r}; choose from {sorted(BACKGROUNDS)}")
    return BACKGROUNDS[name](seed)
