"""Render sessions of one scene, lent to streaming sessions and taken back.

A server opens a renderer for every session it sets up. Closing one does not give back
all of its native memory (wgpu on lavapipe): 16 sessions of the 96x54 streaming scene,
opened and closed in turn, grew the process by 8-9 MB each (362 -> 508 MB), while
Python's own heap stayed flat. Renderers of the same scene and size are
interchangeable (every draw names what it shows; a pose cached for a frame is the
scene's own), so a session takes an idle one and gives it back at its end: a server
holds at most as many as it ever ran sessions at once.
"""

from __future__ import annotations

import threading

from revi.render.layer import RenderSession
from revi.scene.scene import Scene


class RendererPool:
    def __init__(self, scene: Scene, size: tuple[int, int] | None = None):
        self.scene, self.size = scene, size
        self._idle: list[RenderSession] = []
        self._lock = threading.Lock()
        self.opened = 0  # renderers made so far

    def acquire(self) -> RenderSession:
        with self._lock:
            if self._idle:
                return self._idle.pop()
            self.opened += 1
        from revi import render

        return render.open(self.scene, self.size)

    def release(self, session: RenderSession) -> None:
        with self._lock:
            self._idle.append(session)

    def close(self) -> None:
        with self._lock:
            idle, self._idle = self._idle, []
        for session in idle:
            session.close()
