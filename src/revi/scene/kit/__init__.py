"""Procedural content: a Mixamo-style 65-joint rig, humanoids, motions and backgrounds."""
