"""Looks: the UsdPreviewSurface materials under /Burn/Looks and their binding."""

from __future__ import annotations

from pxr import Sdf, Usd, UsdGeom, UsdShade

from burnbake.outputs.usd.names import EMISSION_PRIMVAR


def _primvar_reader(stage, material_path: Sdf.Path, name: str, varname: str, fallback):
    """A UsdPrimvarReader_float3 (a 3-tuple ``fallback``) or _float (a float) shader reading
    ``varname``; returns its ``result`` output."""
    vector = isinstance(fallback, tuple)
    reader = UsdShade.Shader.Define(stage, material_path.AppendChild(name))
    reader.CreateIdAttr("UsdPrimvarReader_float3" if vector else "UsdPrimvarReader_float")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set(varname)
    value_type = Sdf.ValueTypeNames.Float3 if vector else Sdf.ValueTypeNames.Float
    reader.CreateInput("fallback", value_type).Set(fallback)
    return reader.CreateOutput("result", value_type)


def _preview_surface(stage, material: UsdShade.Material, *, roughness: float) -> UsdShade.Shader:
    surface = UsdShade.Shader.Define(stage, material.GetPath().AppendChild("Surface"))
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(roughness))
    surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    return surface


def define_looks(stage: Usd.Stage, looks_path: Sdf.Path, *, roughness: float) -> UsdShade.Material:
    """/Burn/Looks and its Burnt material: a UsdPreviewSurface whose diffuse colour is the mesh's
    displayColor (the albedo: base, char, ash) and whose emissive colour is its burn:emission
    (the glow, linear HDR, black where cold)."""
    UsdGeom.Scope.Define(stage, looks_path)
    material = UsdShade.Material.Define(stage, looks_path.AppendChild("Burnt"))
    color = _primvar_reader(stage, material.GetPath(), "DisplayColor", "displayColor",
                            (0.5, 0.5, 0.5))
    glow = _primvar_reader(stage, material.GetPath(), "Emission", EMISSION_PRIMVAR,
                           (0.0, 0.0, 0.0))
    surface = _preview_surface(stage, material, roughness=roughness)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(color)
    surface.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(glow)
    return material


def define_flame_material(stage: Usd.Stage, looks_path: Sdf.Path) -> UsdShade.Material:
    """Looks/Flame: black diffuse, emission = the instance's burn:emission (linear HDR, the
    flame ramp at its temperature, so the surface only has to glow with it)."""
    material = UsdShade.Material.Define(stage, looks_path.AppendChild("Flame"))
    color = _primvar_reader(stage, material.GetPath(), "Emission", EMISSION_PRIMVAR,
                            (3.0, 0.6, 0.05))
    surface = _preview_surface(stage, material, roughness=1.0)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set((0.0, 0.0, 0.0))
    surface.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(color)
    return material


def define_smoke_material(stage: Usd.Stage, looks_path: Sdf.Path) -> UsdShade.Material:
    """Looks/Smoke: a rough diffuse surface coloured by the instance's displayColor (grey where
    none is read) and as opaque as its displayOpacity, so a puff fades as it ages."""
    material = UsdShade.Material.Define(stage, looks_path.AppendChild("Smoke"))
    path = material.GetPath()
    color = _primvar_reader(stage, path, "DisplayColor", "displayColor", (0.5, 0.5, 0.5))
    opacity = _primvar_reader(stage, path, "DisplayOpacity", "displayOpacity", 1.0)
    surface = _preview_surface(stage, material, roughness=1.0)
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(color)
    surface.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(opacity)
    return material


def bind_material(prim: Usd.Prim, material: UsdShade.Material) -> None:
    """Bind ``material`` to ``prim``, applying MaterialBindingAPI (validators require it)."""
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)

