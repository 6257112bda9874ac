"""What makes a stage a cache `info` and `preview` can use, beyond opening: it composed without
USD's complaints (a sublayer cycle, an unreadable sublayer), its /Burn/Mesh has points and
burn:state, and those points are finite at every frame. Each refusal is one InputError line;
USD's own diagnostics are caught rather than printed beside it."""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile

import numpy as np
from pxr import Usd, UsdGeom

from burnbake.base.errors import InputError
from burnbake.outputs.usd.names import MESH_PATH, STATE_PRIMVAR

INCOMPLETE = "not a complete burnbake cache"
# "Warning: in _ReportErrors at line N of FILE -- MESSAGE (instantiating stage on ...)"
_DIAGNOSTIC = re.compile(r"^(?:Warning|Error|Coding Error|Runtime Error): in \S+ at line \d+ of "
                         r"\S+ -- (?P<what>.*?)(?: \(instantiating stage on stage .*\))?$")


@contextlib.contextmanager
def usd_diagnostics():
    """Collect what USD prints on stderr (file descriptor 2) inside the block: yields a list
    that holds, after the block, the messages of its diagnostics. Anything else it printed is
    written back to stderr as it was."""
    found: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield found
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            other = []
            for line in sink.read().decode("utf-8", "replace").splitlines():
                m = _DIAGNOSTIC.match(line.strip())
                (found.append(m["what"]) if m else other.append(line))
            if other:
                print("\n".join(other), file=sys.stderr)


def open_stage_quietly(path: str):
    """Usd.Stage.Open of ``path``, refusing (InputError) a stage USD complained about while
    composing it. Tf.ErrorException passes through (the caller words it)."""
    with usd_diagnostics() as said:
        stage = Usd.Stage.Open(path, Usd.Stage.LoadAll)
    if said:
        more = f" (and {len(said) - 1} more)" if len(said) > 1 else ""
        raise InputError(path, f"USD could not compose it: {' '.join(said[0].split())}{more}")
    return stage


def refuse_incomplete(stage, path, frames) -> None:
    """The checks `info` and `preview` share: /Burn/Mesh has points, burn:state (unless the
    cache recorded that cache.primvars left it out) and finite points at every frame."""
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(MESH_PATH))
    points = mesh.GetPointsAttr()
    if not frames or not len(points.Get(frames[0]) or ()):
        raise InputError(path, f"{INCOMPLETE}: {MESH_PATH} has no points at any frame")
    state = UsdGeom.PrimvarsAPI(mesh).GetPrimvar(STATE_PRIMVAR)
    written = mesh.GetPrim().GetCustomDataByKey("burnbake:primvars")
    written = written if isinstance(written, str) else None
    authored = bool(state) and state.GetAttr().HasAuthoredValue()
    if not authored and (written is None or STATE_PRIMVAR in written.split(",")):
        raise InputError(path, f"{INCOMPLETE}: {MESH_PATH} has no {STATE_PRIMVAR} primvar")
    bad = [f for f in frames if not np.isfinite(np.asarray(points.Get(f) or (), np.float32)).all()]
    if bad:
        shown = ", ".join(str(f) for f in bad[:5]) + (", ..." if len(bad) > 5 else "")
        raise InputError(path, f"{INCOMPLETE}: {MESH_PATH} has non-finite points (NaN or inf) "
                               f"at {len(bad)} of {len(frames)} frames: {shown}")
