"""Shared fixtures: the real test meshes (tests/data, shipped; ../shared/models for the two
whose licences keep them out of the repository) and small meshes made here."""

import os
import pathlib

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent
DATA = pathlib.Path(__file__).resolve().parent / "data"  # shipped: see data/LICENSES.md
# ../shared/models beside the checkout, or where BURNBAKE_TEST_MODELS says (a worktree elsewhere)
SHARED_MODELS = pathlib.Path(os.environ.get("BURNBAKE_TEST_MODELS")
                             or REPO.parent / "shared" / "models")
# the real meshes the tests name that the repository may not ship (data/LICENSES.md)
NOT_SHIPPED = ("bunny.ply", "chair_model.obj")


class _Models:
    """``models / NAME``: the shipped copy in tests/data, else ../shared/models' (the bunny
    and the chair only), else the test is skipped."""

    def __truediv__(self, name: str) -> pathlib.Path:
        if (DATA / name).is_file():
            return DATA / name
        if (SHARED_MODELS / name).is_file():
            return SHARED_MODELS / name
        pytest.skip(f"{name} is not shipped (tests/data/LICENSES.md) and ../shared/models "
                    "is not present")

    def is_dir(self) -> bool:  # for the callers that asked whether ../shared was there
        return True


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
