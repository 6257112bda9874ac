"""Prim paths, primvar names and the other constants every part of the cache shares."""

from __future__ import annotations

import numpy as np
from pxr import Sdf

# Vertex states as stored in burn:state (MODEL's COLD, READY, BURNING, BURNT, INERT).
from burnbake.physics import STATE_NAMES  # noqa: F401  plain constants: physics/__init__ imports no numba

ROOT_PATH = Sdf.Path("/Burn")
MESH_PATH = ROOT_PATH.AppendChild("Mesh")
LOOKS_PATH = ROOT_PATH.AppendChild("Looks")
BLOCKS_PATH = ROOT_PATH.AppendChild("Blocks")
FIRE_PATH = ROOT_PATH.AppendChild("Fire")
SMOKE_PATH = ROOT_PATH.AppendChild("Smoke")
INSTANCERS = {"Blocks": BLOCKS_PATH, "Fire": FIRE_PATH, "Smoke": SMOKE_PATH}
# The pools as UsdGeom.Points (live particles only), beside their instancers (points.py).
FIRE_POINTS_PATH = ROOT_PATH.AppendChild("FirePoints")
SMOKE_POINTS_PATH = ROOT_PATH.AppendChild("SmokePoints")
POINTS = {"FirePoints": FIRE_POINTS_PATH, "SmokePoints": SMOKE_POINTS_PATH}
# particles.schema: which prims a pool is written as
PARTICLE_SCHEMAS = ("instancer", "points", "both")


TEMPERATURE_PRIMVAR = "burn:temperature"
CHAR_PRIMVAR = "burn:char"
STATE_PRIMVAR = "burn:state"
OPACITY_PRIMVAR = "burn:opacity"
EMISSION_PRIMVAR = "burn:emission"

TOPOLOGIES = ("constant", "varying")

# The mesh's per-vertex primvars, all written by default (cache.primvars chooses).
MESH_PRIMVARS = ("displayColor", EMISSION_PRIMVAR, TEMPERATURE_PRIMVAR, CHAR_PRIMVAR,
                 STATE_PRIMVAR)

_SUFFIXES = (".usdc", ".usd", ".usda")  # .usda: written as a crate, exported to text at close

# GfRange3f's empty box, (FLT_MAX, -FLT_MAX): what USD's own extent computations give for an
# instancer with every instance hidden, and what UsdGeomBBoxCache reads as "nothing here".
_FLT_MAX = float(np.finfo(np.float32).max)
_EMPTY_EXTENT = np.array([[_FLT_MAX] * 3, [-_FLT_MAX] * 3], np.float32)

# what a reader takes where a cache has no colour: the mesh's albedo, the smoke's colour
DEFAULT_ALBEDO = (0.5, 0.5, 0.5)
DEFAULT_SMOKE = (0.3, 0.3, 0.3)
