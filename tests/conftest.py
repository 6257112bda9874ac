"""Shared fixtures: the real test meshes (tests/data, shipped with their licences) and small
meshes made here (an icosphere, a chair of boxes)."""

import pathlib

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent
DATA = pathlib.Path(__file__).resolve().parent / "data"  # shipped: see data/LICENSES.md


class _Models:
    """``models / NAME``: the shipped copy in tests/data. No test reads ../shared (the
    Stanford bunny and the chair there are not redistributable, so the tests that used them use
    rabbit.obj and write_chair_obj's chair), and a name tests/data lacks fails the test, never
    skips it: a fresh clone runs the whole suite."""

    def __truediv__(self, name: str) -> pathlib.Path:
        path = DATA / name
        if not path.is_file():
            raise FileNotFoundError(f"{path}: a test names a mesh tests/data does not ship")
        return path


MODELS = _Models()


@pytest.fixture
def models_dir():
    """The real test meshes by name: models_dir / "rabbit.obj" (see _Models)."""
    return MODELS


def rest_mesh(vertices, faces, name="test", face_uv=None):
    """A RestMesh made from arrays (no file)."""
    from burnbake.inputs.mesh import RestMesh

    faces = np.ascontiguousarray(faces, np.int32)
    return RestMesh(
        vertices=np.ascontiguousarray(vertices, np.float64), faces=faces, face_uv=face_uv,
        face_group=np.zeros(len(faces), np.int32), group_names=(name,), vertex_color=None,
        source=name, pieces=1, pieces_before_weld=1,
    )


def make_sim(mesh, overrides=(), *, preset="wood", seed=0, fps=24.0, substeps=2, ignite=(),
             up_axis="Y"):
    """(model, simulation) for a RestMesh on the CPU backend."""
    from burnbake.backends.cpu import CpuBackend
    from burnbake.run.bake import prepare
    from burnbake.inputs.preset import load_preset

    p = load_preset(preset, list(overrides))
    return prepare(mesh, p, CpuBackend(), fps=fps, substeps=substeps, seed=seed, ignite=ignite,
                   up_axis=up_axis)


def bake_ball(folder, *, subdivisions=3, frames="1:30", overrides=(), uv=False, up_axis="Y"):
    """A cache of an icosphere (with spherical uvs when ``uv``) baked in one thread into
    ``folder``/ball.usdc; returns its path."""
    import trimesh

    from burnbake import bake

    folder = pathlib.Path(folder)
    mesh = trimesh.creation.icosphere(subdivisions)
    if uv:
        x, y, z = mesh.vertices.T
        mesh.visual = trimesh.visual.TextureVisuals(uv=np.stack(
            [0.5 + np.arctan2(z, x) / (2 * np.pi), 0.5 + np.arcsin(np.clip(y, -1, 1)) / np.pi], 1))
    mesh.export(folder / "ball.obj")
    out = folder / "ball.usdc"
    bake(folder / "ball.obj", output=out, frames=frames, overrides=list(overrides), threads=1,
         up_axis=up_axis)
    return out


def have_alembic() -> bool:
    """Whether the Alembic bindings (alembic3d, the burnbake[alembic] extra) import."""
    try:
        import alembic3d  # noqa: F401
    except ImportError:
        return False
    return True


# A chair of boxes: (object name, box min, box max). The legs and the back are inset on the seat,
# so no corner of theirs meets one of the seat's: welding joins each box's own sides, never two
# boxes.
CHAIR_BOXES = (
    ("seat", (0.0, 0.45, 0.0), (0.5, 0.5, 0.5)),
    ("back", (0.02, 0.5, 0.44), (0.48, 1.0, 0.5)),
    ("leg_fl", (0.02, 0.0, 0.02), (0.06, 0.45, 0.06)),
    ("leg_fr", (0.44, 0.0, 0.02), (0.48, 0.45, 0.06)),
    ("leg_bl", (0.02, 0.0, 0.40), (0.06, 0.45, 0.44)),
    ("leg_br", (0.44, 0.0, 0.40), (0.48, 0.45, 0.44)),
)
# each side of a unit box: four corners (bit x, y, z), counter-clockwise seen from outside
_BOX_SIDES = ((0, 2, 6, 4), (1, 5, 7, 3), (0, 4, 5, 1), (2, 3, 7, 6), (0, 1, 3, 2), (4, 6, 7, 5))


def write_chair_obj(path):
    """An OBJ chair (a seat, a back, four legs; one ``o`` object each) written the way the
    furniture exports the tests met were: every side of every box has its own four vertices and
    its own uv square (split seams), and every triangle is written twice, once reversed
    (double-sided). Loading welds each box back into one closed piece (6 pieces from 36 sides)
    and drops the reversed twins. Returns ``path``."""
    path = pathlib.Path(path)
    lines, v = [], 0
    for name, lo, hi in CHAIR_BOXES:
        lines.append(f"o {name}")
        corners = [[(lo, hi)[(bit >> axis) & 1][axis] for axis in range(3)] for bit in range(8)]
        for side in _BOX_SIDES:
            for corner, uv in zip(side, ((0, 0), (1, 0), (1, 1), (0, 1))):
                lines.append("v {:g} {:g} {:g}".format(*corners[corner]))
                lines.append(f"vt {uv[0]} {uv[1]}")
            a, b, c, d = (f"{v + k}/{v + k}" for k in (1, 2, 3, 4))
            lines += [f"f {a} {b} {c}", f"f {a} {c} {d}", f"f {a} {c} {b}", f"f {a} {d} {c}"]
            v += 4
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="session")
def chair_path(tmp_path_factory):
    """The chair of boxes (write_chair_obj) as tests/…/chair.obj."""
    return write_chair_obj(tmp_path_factory.mktemp("chair") / "chair.obj")
