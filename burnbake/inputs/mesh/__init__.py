"""Mesh preparation (MODEL §1): load any mesh trimesh reads, flatten, weld, clean and refine it.

Everything here is plain numpy/scipy/trimesh: it runs once per bake, before the kernels. The result
is a :class:`RestMesh`, the welded triangle mesh every later stage burns. Bad input is refused with
:class:`burnbake.base.errors.InputError` (one line naming the file and what was expected).

rest     RestMesh, its diagonal, faces by group name, the one-line refusal
read     load_mesh: a file through trimesh, flattened
clean    weld, drop degenerate faces, wind outward; from_arrays
graph    edges and connected pieces
refine   conforming midpoint refinement
winding  consistent outward winding
"""

from burnbake.inputs.mesh.clean import drop_degenerate, from_arrays, weld
from burnbake.inputs.mesh.graph import count_pieces, face_components, mesh_edges
from burnbake.inputs.mesh.read import SUPPORTED_FORMATS, load_mesh
from burnbake.inputs.mesh.refine import refine
from burnbake.inputs.mesh.rest import RestMesh, bbox_diagonal, faces_named

__all__ = ["RestMesh", "SUPPORTED_FORMATS", "bbox_diagonal", "count_pieces", "drop_degenerate",
           "face_components", "faces_named", "from_arrays", "load_mesh", "mesh_edges", "refine",
           "weld"]
