"""A scene from the user's own glTF files: the cast stood on the background's floor, in
rows that fit the set, and a camera that frames it from inside the set
(`revi.scene.framing`)."""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image as PILImage

from revi.scene.asset import Asset, load_asset
from revi.scene.errors import SceneError
from revi.scene.framing import (
    ELEVATION,
    Stage,
    eye_directions,
    fit_radius,
    path_angles,
)
from revi.scene.kit.background import BACKGROUNDS, build_background
from revi.scene.scene import Scene
from revi.scene.spec import SKY, CameraPath, Environment, Placement, SceneAsset, SceneSpec

GAP = 0.4  # metres between neighbouring assets
FOVS = (50.0, 55.0, 60.0, 65.0, 70.0, 75.0)  # widened, in turn, when the set is tight
SWEEP = 90.0  # an orbit turns this far over the clip (the paper's: at least 90)
STILL_MOTION = 0.02  # of the asset's height: a vertex moving less does not animate it
MOTION_SAMPLES = 16  # frames over the clip the motion check poses
LONGEST = "longest"
ZOOM = 0.7  # an orbit-zoom ends this close (of its start radius)


@dataclass
class Imported:
    """The scene, what the import noticed that the user should know, and the files it
    copies into the scene folder beside the assets (a user's environment map)."""

    scene: Scene
    notes: list[str] = field(default_factory=list)
    files: dict[str, Path] = field(default_factory=dict)

    def save(self, folder: str | Path) -> Path:
        folder = Path(folder)
        path = self.scene.save(folder)
        for name, source in self.files.items():
            shutil.copyfile(source, folder / name)
        return path


def guess_kind(asset: Asset) -> str:
    """Skinned: a character; morph targets only: an avatar; otherwise a prop."""
    if asset.layout.skin_joint_count:
        return "character"
    return "avatar" if asset.layout.morph_count else "prop"


def _unique_id(stem: str, taken: set[str]) -> str:
    base = "".join(c if c.isalnum() or c in "_.-" else "_" for c in stem) or "asset"
    name, k = base, 1
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    taken.add(name)
    return name


def choose_animation(asset: Asset, which: str | None, notes: list[str]) -> int | None:
    """The animation `asset` plays: `which` by name, or the longest (the default: a
    rig's first animation is often a near-still bind or T-pose)."""
    if not asset.animations:
        return None
    durations = [a.duration for a in asset.animations]
    longest = int(np.argmax(durations))
    if which in (None, LONGEST):
        return longest
    names = [a.name for a in asset.animations]
    if which in names:
        return names.index(which)
    notes.append(
        f"{asset.id}: no animation {which[:40]!r}; it plays its longest, "
        f"{asset.animations[longest].name[:40]!r}"
    )
    return longest


def _environment_file(path: Path) -> Path:
    """A user's environment map, checked before it is copied: an equirectangular image."""
    if path.suffix.lower() not in (".png", ".jpg", ".jpeg"):
        raise SceneError(f"environment map {path.name}: give an equirectangular .png or .jpg")
    try:
        with PILImage.open(path) as im:
            im.verify()
    except OSError as exc:
        raise SceneError(f"environment map {path.name}: not a readable image ({exc})") from None
    return path


def _load_background(background: str | None, taken: set[str]) -> Asset | None:
    if not background:
        return None
    bg_id = _unique_id("background", taken)
    if background in BACKGROUNDS:
        return Asset(bg_id, "background", build_background(background))
    return load_asset(background, kind="background", asset_id=bg_id)


def _scale_of(asset: Asset, box: np.ndarray, height: float | None) -> float:
    """Characters and avatars scaled to `height` metres; props keep their size."""
    tall = float(box[1, 1] - box[0, 1])
    if height is None or asset.kind == "prop" or tall <= 0:
        return 1.0
    return height / tall


def _rows(footprints: np.ndarray, rows: int) -> np.ndarray:
    """Slot centres (N, 2: x, z) for footprints (N, 2: width, depth) in `rows` rows,
    filled in turn, each row centred on x = 0, the first row in front (+z), the rows
    behind shifted half a slot so that they show between the front ones."""
    n = len(footprints)
    per_row = int(np.ceil(n / rows))
    slots = np.zeros((n, 2))
    depth = float(footprints[:, 1].max()) + GAP
    for r in range(rows):
        members = list(range(r * per_row, min((r + 1) * per_row, n)))
        widths = footprints[members, 0]
        x = -(widths.sum() + GAP * (len(members) - 1)) / 2 + (0.5 * GAP if r % 2 else 0.0)
        for i, w in zip(members, widths, strict=True):
            slots[i] = (x + w / 2, -r * depth)
            x += w + GAP
    slots[:, 1] -= slots[:, 1].mean()
    return slots


def _corners(boxes: list[np.ndarray]) -> np.ndarray:
    """The 8 corners of each (2, 3) box, (8 x boxes, 3)."""
    pick = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    return np.concatenate([b[pick, [0, 1, 2]] for b in boxes])


@dataclass(frozen=True)
class Framing:
    placements: list[Placement]
    camera: CameraPath
    overshoot: float  # needed radius / allowed one (<= 1: the cast fits the set)


def _placed(scaled, slots, centre, floor) -> list[np.ndarray]:
    """Each (scaled) box moved onto its slot about `centre`, its bottom on `floor`."""
    out = []
    for box, (x, z) in zip(scaled, slots, strict=True):
        middle = box.mean(axis=0)
        out.append(box + [centre[0] + x - middle[0], floor - box[0, 1], centre[2] + z - middle[2]])
    return out


def frame_cast(boxes, scales, stage: Stage | None, kind: str, size) -> tuple[Framing, list[str]]:
    """The cast (its boxes over the clip, scaled by `scales`) in rows at the set's centre
    and a camera on `kind`'s path: the narrowest field of view, then the fewest rows (an
    orbit sees a long row end-on), at which it fits the set; where none does, the
    tightest try, and a note."""
    scaled = [b * s for b, s in zip(boxes, scales, strict=True)]
    footprints = np.array([[b[1, 0] - b[0, 0], b[1, 2] - b[0, 2]] for b in scaled])
    centre = stage.centre if stage is not None else np.zeros(3)
    floor = stage.floor(centre[0], centre[2]) if stage is not None else 0.0
    tallest = max(float(b[1, 1] - b[0, 1]) for b in scaled)
    target = np.array([centre[0], floor + tallest / 2, centre[2]])
    angles = path_angles(kind, 0.0, SWEEP)
    allowed = np.inf
    if stage is not None:
        reach = stage.reach(target, eye_directions(angles))
        allowed = float(reach.min()) / np.sqrt(1 + ELEVATION**2)
    aspect = size[0] / size[1]
    tries = []
    layouts = [
        _placed(scaled, _rows(footprints, rows), centre, floor)
        for rows in range(1, int(np.ceil(np.sqrt(len(boxes)))) + 1)
    ]
    for fov in FOVS:
        for placed in layouts:
            need = fit_radius(_corners(placed), target, angles, fov, aspect)
            if kind == "orbit-zoom":  # zoomed in, every asset's centre still in view
                centres = np.array([b.mean(axis=0) for b in placed])
                need = max(need, fit_radius(centres, target, angles, fov, aspect) / ZOOM)
            radius = max(min(need, allowed), 0.1)
            camera = CameraPath(
                kind=kind,
                target=tuple(float(v) for v in target),
                radius=float(radius),
                height=float(ELEVATION * radius),
                fov_degrees=fov,
                sweep_degrees=SWEEP,
                zoom=ZOOM,
            )
            moves = [b[0] - o[0] for b, o in zip(placed, scaled, strict=True)]
            placements = [
                Placement(translation=tuple(float(v) for v in m), scale=float(s))
                for m, s in zip(moves, scales, strict=True)
            ]
            framing = Framing(placements, camera, need / allowed if allowed > 0 else np.inf)
            if framing.overshoot <= 1.0:
                return framing, []
            tries.append(framing)
    best = min(tries, key=lambda t: t.overshoot)
    return best, [
        f"the cast needs {best.overshoot:.2f}x the room the set leaves the camera: "
        "its outer assets may leave the view (fewer assets, --height, or a larger background)"
    ]


def motion_note(scene: Scene, asset_id: str, vertices: np.ndarray) -> str | None:
    """A note if the asset's animation barely moves it over the clip (posed `vertices`)."""
    entry = next(e for e in scene.spec.assets if e.id == asset_id)
    asset = scene.assets[asset_id]
    if entry.animation is None or not asset.animations:
        return None
    travel = float(np.linalg.norm(vertices - vertices[0], axis=2).max())
    box = clip_bounds(vertices)
    if travel >= STILL_MOTION * max(float(box[1, 1] - box[0, 1]), 1e-6):
        return None
    name = asset.animations[entry.animation].name
    return (
        f"{asset_id}: its animation {name[:40]!r} barely moves it ({travel:.3f} m at most "
        "over the clip); choose another with --animation"
    )


def posed_vertices(scene: Scene, asset_id: str) -> np.ndarray:
    """The asset's vertices (F, V, 3) at `MOTION_SAMPLES` frames spread over the clip,
    as it plays, in its own space: exact, where `Asset.bounds` is a safe, loose box."""
    frames = np.unique(np.linspace(0, scene.frames - 1, MOTION_SAMPLES).astype(int))
    asset = scene.assets[asset_id]
    w = scene.weights(asset_id, frames)
    return np.stack([asset.vertex_controls(x).reshape(-1, 3) for x in w])


def clip_bounds(vertices: np.ndarray) -> np.ndarray:
    """The box (2, 3) of posed vertices (F, V, 3) over the clip."""
    flat = vertices.reshape(-1, 3)
    return np.stack([flat.min(axis=0), flat.max(axis=0)])


def import_scene(
    files: list[Path],
    background: str | None = "stage",
    camera: str = "still",
    seconds: float = 5.0,
    fps: int = 60,
    size: tuple[int, int] = (640, 360),
    height: float | None = None,
    animation: str | None = LONGEST,
    environment: str | Path | None = SKY,
) -> Imported:
    """`background` is a kit name or a glTF file; each asset plays `animation` (a name,
    or its longest), scaled to `height` metres if given (characters and avatars), lit by
    `environment`: "sky" (generated), an equirectangular image, or None (ambient only)."""
    taken: set[str] = set()
    notes: list[str] = []
    bg = _load_background(background, taken)
    assets: dict[str, Asset] = {bg.id: bg} if bg else {}
    entries = [SceneAsset(id=bg.id, kind="background", source=f"assets/{bg.id}.glb")] if bg else []
    cast = []
    for f in files:
        probe = load_asset(f)
        asset = Asset(_unique_id(Path(f).stem, taken), guess_kind(probe), probe.document, Path(f))
        assets[asset.id] = asset
        cast.append(asset)
        entries.append(
            SceneAsset(
                id=asset.id,
                kind=asset.kind,
                source=f"assets/{asset.id}.glb",
                animation=choose_animation(asset, animation, notes),
            )
        )
    files = {}
    ibl = None if environment is None else str(environment)
    if environment is not None and ibl != SKY:
        ibl = "environment" + Path(environment).suffix.lower()
        files[ibl] = _environment_file(Path(environment))
    spec = SceneSpec(
        name="imported",
        fps=fps,
        frames=max(1, int(round(seconds * fps))),
        width=size[0],
        height=size[1],
        assets=entries,
        environment=Environment(ibl=ibl),
    )
    draft = Scene(spec, assets)
    posed = {a.id: posed_vertices(draft, a.id) for a in cast}
    notes += [n for a in cast if (n := motion_note(draft, a.id, posed[a.id]))]
    boxes = [clip_bounds(posed[a.id]) for a in cast]
    scales = [_scale_of(a, b, height) for a, b in zip(cast, boxes, strict=True)]
    framing, framing_notes = frame_cast(boxes, scales, Stage.of(bg), camera, size)
    where = dict(zip([a.id for a in cast], framing.placements, strict=True))
    entries = [e.model_copy(update={"placement": where.get(e.id, e.placement)}) for e in entries]
    scene = Scene(spec.model_copy(update={"assets": entries, "camera": framing.camera}), assets)
    docs = [f"{a.id}: {note}" for a in cast for note in a.document.notes]
    return Imported(scene, [*docs, *notes, *framing_notes], files)
