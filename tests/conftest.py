"""Shared fixtures: everything runs headless, and MuJoCo's warnings stay out of the checkout.

MuJoCo's default warning handler appends each warning to ``MUJOCO_LOG.TXT`` in the working
folder (the checkout, under pytest): tests that make a simulation diverge on purpose left one
there. Every test runs with the warnings kept in a list instead (``mujoco_warnings`` is that
list, for a test that wants to look at them); the simulation still sees every warning through
``MjData.warning``, which is how it reports a divergence.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # for code that makes its own GL context

import pytest  # noqa: E402

from rhex_mj.errors import mujoco_warnings_kept  # noqa: E402


@pytest.fixture(autouse=True)
def mujoco_warnings():
    with mujoco_warnings_kept() as kept:
        yield kept
