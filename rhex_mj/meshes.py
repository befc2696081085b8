"""Make the C-leg's visual mesh: ``python -m rhex_mj.meshes`` rewrites ``assets/meshes/c_leg.stl``.

The mesh is only drawn (the leg collides through the capsule chain in ``rhex.xml``), so it may
be as smooth as we like. It is a rectangular bar swept along a half circle from the hip
(the origin) to the toe (0, 0, -2r), bulging toward +x, the same arc the capsules follow.
Running this again reproduces the committed file byte for byte.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import trimesh

from rhex_mj.errors import ArgumentParser, run_cli
from rhex_mj.output import atomic_save, check_output_file
from rhex_mj.paths import ASSETS_DIR

ARC_RADIUS_M = 0.0506  # puts the thin arc's centroid 0.060 m from the hip (thesis Table 3.1)
BAR_WIDTH_M = 0.018  # along the hip axis (y)
BAR_THICKNESS_M = 0.010  # radial
SEGMENTS = 48


def c_leg_mesh(radius: float = ARC_RADIUS_M, width: float = BAR_WIDTH_M,
               thickness: float = BAR_THICKNESS_M, segments: int = SEGMENTS) -> trimesh.Trimesh:
    """A closed, outward-facing triangle mesh of the C-leg in its body frame."""
    s = np.linspace(0.0, np.pi, segments + 1)
    centre = np.array([0.0, 0.0, -radius])
    radial = np.stack([np.sin(s), np.zeros_like(s), np.cos(s)], axis=1)
    inner, outer = radius - thickness / 2, radius + thickness / 2
    half_w = width / 2
    # Four corners of the cross-section at each station: (radius, y).
    corners = [(inner, -half_w), (outer, -half_w), (outer, half_w), (inner, half_w)]
    vertices = []
    for rad, y in corners:
        ring = centre + rad * radial
        ring[:, 1] = y
        vertices.append(ring)
    vertices = np.concatenate(vertices)  # corner-major: index = c * (segments+1) + k
    n = segments + 1
    faces = []
    for c in range(4):
        c2 = (c + 1) % 4
        for k in range(segments):
            a, b = c * n + k, c * n + k + 1
            a2, b2 = c2 * n + k, c2 * n + k + 1
            faces += [(a, a2, b), (b, a2, b2)]
    # End caps (hip end k = 0 and toe end k = segments).
    for k, flip in ((0, False), (segments, True)):
        quad = [c * n + k for c in range(4)]
        tris = [(quad[0], quad[1], quad[2]), (quad[0], quad[2], quad[3])]
        faces += [(t[0], t[2], t[1]) if flip else t for t in tris]
    mesh = trimesh.Trimesh(vertices=vertices, faces=np.array(faces), process=False)
    if mesh.volume < 0:  # wound inward: flip every face so normals point out
        mesh.invert()
    return mesh


def write_c_leg(path: Path) -> Path:
    """Write the mesh as binary STL to ``path``, whole or not at all (``output.atomic_save``)."""
    data = c_leg_mesh().export(file_type="stl")
    return atomic_save(path, lambda tmp: tmp.write_bytes(data), "mesh")


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m rhex_mj.meshes", description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, default=ASSETS_DIR / "meshes" / "c_leg.stl",
                        help="where to write the STL (default: the committed asset)")
    args = parser.parse_args(argv)
    out = write_c_leg(check_output_file(args.output, "--output"))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
