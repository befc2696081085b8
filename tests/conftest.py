"""Shared fixtures: everything runs headless."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
