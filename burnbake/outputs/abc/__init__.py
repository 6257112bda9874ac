"""The Alembic export (`burnbake export --to abc`): a cache as one Ogawa .abc archive.

    /Burn            Xform: identity, or the turn that stands a Z-up cache up in Y-up Alembic
      Mesh           Xform (identity): the object importers make, named for it
        MeshShape    PolyMesh: per frame positions, normals (vertex), velocities (units per
                     second), and the arbitrary geometry parameters Cd (displayColor, the
                     albedo), emission (linear HDR), temperature, char (those the cache has);
                     faces (clockwise, Alembic's winding) and uvs (face-varying) once for
                     constant topology, every frame for varying
      Fire/FireShape, Smoke/SmokeShape
                     Points: per frame the live particles' positions, ids, velocities, widths
                     (diameters) and Cd; temperature and emission (Fire), opacity (Smoke)

One uniform time sampling for every object: frame f at f / fps (a frame subset with a stride
steps stride / fps; an uneven one is acyclic). By module: arrays (numpy → imath, and the
lifetime rule the bindings need), source (the cache's frames in Alembic's conventions: clockwise
faces, live particles), objects (the Alembic objects), writer (write_alembic: the temporary, the
rename, the report). The bindings (the `alembic3d` wheel, the optional extra `burnbake[alembic]`)
are imported when an export runs, never at import.
"""

from burnbake.outputs.abc.writer import AlembicReport, write_alembic

__all__ = ["AlembicReport", "write_alembic"]
