"""burnbake cache: a Blender add-on (one file) that imports a burnbake USD cache ready to render.

Blender's USD importer brings a cache's FirePoints and SmokePoints in as point clouds with all
their attributes but no material (Cycles draws them as plain grey spheres). File > Import >
burnbake cache runs that importer, then gives

- FirePoints an emission material: the colour is each flame's ``burn:emission`` (linear HDR,
  the flame ramp at its temperature; a blackbody of ``burn:temperature`` where a cache has no
  emission), the size its ``radius``, the edge of each sphere fading to transparent so the
  flames read as soft glowing tongues, not balls; flames cast no shadow (they are light);
- SmokePoints a transparent material: ``displayColor`` (grey wood smoke, black soot) as opaque
  as ``displayOpacity`` (a puff fades as it ages), softer still at the edges;
- the mesh its Burnt material as the importer builds it (``displayColor`` the albedo,
  ``burn:emission`` the glow; one is made the same way where the importer made none).

Install: ``burnbake blender-addon --output burnbake_cache.py``, then in Blender Edit >
Preferences > Add-ons > Install from Disk (the arrow menu at the top right), pick the file and
tick "burnbake cache". Headless (``blender -b`` or the ``bpy`` module): install and enable it
with ``bpy.ops.preferences.addon_install(filepath=...)`` and
``bpy.ops.preferences.addon_enable(module="burnbake_cache")``, then call
``bpy.ops.import_scene.burnbake_cache(filepath="bunny.usdc")``; ``add_stage=True`` adds a
camera, a key light and a ground under the object (what ``burnbake preview`` shows).

This file imports nothing of burnbake: Blender's Python runs it, not burnbake's.
"""

import math

import bpy
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ImportHelper
from mathutils import Vector

bl_info = {
    "name": "burnbake cache",
    "author": "burnbake",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "File > Import > burnbake cache (.usd, .usdc, .usda)",
    "description": "Import a burnbake burn cache (USD) with fire, smoke and burnt materials",
    "category": "Import-Export",
}

FIRE_MATERIAL = "burnbake Fire"
SMOKE_MATERIAL = "burnbake Smoke"
BURNT_MATERIAL = "Burnt"
# the cache's prim names (burnbake.outputs.usd.names)
FIRE_POINTS = "FirePoints"
SMOKE_POINTS = "SmokePoints"
MESH = "Mesh"
EMISSION = "burn:emission"
TEMPERATURE = "burn:temperature"
# flames' blackbody where only a temperature is there: dying red to yellow at birth (the wood
# preset's flame_kelvin) and the luminance at birth (its flame_intensity) times t²
FLAME_KELVIN = (1100.0, 1900.0)
FLAME_INTENSITY = 6.0
# a flame's sphere is FIRE_OPACITY · (1 − facing)^FIRE_EDGE_POWER opaque: a soft glow whose
# neighbours and the burning wood behind show through, not a ball
FIRE_OPACITY = 0.6
FIRE_EDGE_POWER = 2.0
# smoke: α = SMOKE_DENSITY · displayOpacity · (1 − facing)^4 per surface a ray crosses (twice a
# puff), the preview's puff (α = ½ · opacity · (1 − ρ²)², ρ the distance from its centre in
# radii, as cos θ = √(1 − ρ²) on a sphere), so a plume of a thousand puffs stays a haze
SMOKE_DENSITY = 0.25
SMOKE_EDGE_POWER = 4.0
# Cycles stops at this many transparent surfaces: a plume of overlapping puffs needs many
TRANSPARENT_BOUNCES = 64
# object pass indices: a render's object-index pass tells the fire, the smoke and the ground
PASS_FIRE, PASS_SMOKE, PASS_MESH, PASS_GROUND = 1, 2, 3, 4


def _nodes(material):
    """An empty node tree on ``material`` with its output node."""
    material.use_nodes = True
    tree = material.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    out.location = (600, 0)
    return tree, out


def _attribute(tree, name, x, y):
    node = tree.nodes.new("ShaderNodeAttribute")
    node.attribute_type = "GEOMETRY"
    node.attribute_name = name
    node.location = (x, y)
    return node


def _edge_fade(tree, power, x, y):
    """A factor 1 where a sphere faces the camera falling to 0 at its rim: (1 − facing)^power."""
    weight = tree.nodes.new("ShaderNodeLayerWeight")
    weight.inputs["Blend"].default_value = 0.5
    weight.location = (x, y)
    invert = tree.nodes.new("ShaderNodeMath")
    invert.operation = "SUBTRACT"
    invert.inputs[0].default_value = 1.0
    invert.location = (x + 180, y)
    tree.links.new(weight.outputs["Facing"], invert.inputs[1])
    shape = tree.nodes.new("ShaderNodeMath")
    shape.operation = "POWER"
    shape.inputs[1].default_value = power
    shape.location = (x + 360, y)
    tree.links.new(invert.outputs[0], shape.inputs[0])
    return shape.outputs[0]


def fire_material(use_emission=True):
    """The flames: emission coloured by burn:emission (else a blackbody of burn:temperature at
    FLAME_INTENSITY·t²), mixed over transparency by the edge fade."""
    mat = bpy.data.materials.get(FIRE_MATERIAL) or bpy.data.materials.new(FIRE_MATERIAL)
    tree, out = _nodes(mat)
    emit = tree.nodes.new("ShaderNodeEmission")
    emit.location = (200, -120)
    if use_emission:
        tree.links.new(_attribute(tree, EMISSION, -400, -120).outputs["Color"],
                       emit.inputs["Color"])
        emit.inputs["Strength"].default_value = 1.0
    else:
        temp = _attribute(tree, TEMPERATURE, -600, -120).outputs["Fac"]
        kelvin = tree.nodes.new("ShaderNodeMapRange")
        kelvin.inputs["To Min"].default_value = FLAME_KELVIN[0]
        kelvin.inputs["To Max"].default_value = FLAME_KELVIN[1]
        kelvin.location = (-400, -60)
        tree.links.new(temp, kelvin.inputs["Value"])
        body = tree.nodes.new("ShaderNodeBlackbody")
        body.location = (-200, -60)
        tree.links.new(kelvin.outputs["Result"], body.inputs["Temperature"])
        square = tree.nodes.new("ShaderNodeMath")
        square.operation = "MULTIPLY"
        square.location = (-400, -240)
        tree.links.new(temp, square.inputs[0])
        tree.links.new(temp, square.inputs[1])
        strength = tree.nodes.new("ShaderNodeMath")
        strength.operation = "MULTIPLY"
        strength.inputs[1].default_value = FLAME_INTENSITY
        strength.location = (-200, -240)
        tree.links.new(square.outputs[0], strength.inputs[0])
        tree.links.new(body.outputs["Color"], emit.inputs["Color"])
        tree.links.new(strength.outputs[0], emit.inputs["Strength"])
    clear = tree.nodes.new("ShaderNodeBsdfTransparent")
    clear.location = (200, 80)
    mix = tree.nodes.new("ShaderNodeMixShader")
    mix.location = (400, 0)
    opacity = tree.nodes.new("ShaderNodeMath")
    opacity.operation = "MULTIPLY"
    opacity.inputs[1].default_value = FIRE_OPACITY
    opacity.location = (200, 240)
    tree.links.new(_edge_fade(tree, FIRE_EDGE_POWER, -400, 200), opacity.inputs[0])
    tree.links.new(opacity.outputs[0], mix.inputs["Fac"])
    tree.links.new(clear.outputs[0], mix.inputs[1])
    tree.links.new(emit.outputs[0], mix.inputs[2])
    tree.links.new(mix.outputs[0], out.inputs["Surface"])
    return mat


def smoke_material():
    """The smoke: a diffuse surface of displayColor over transparency, as opaque as
    SMOKE_DENSITY · displayOpacity times the edge fade."""
    mat = bpy.data.materials.get(SMOKE_MATERIAL) or bpy.data.materials.new(SMOKE_MATERIAL)
    tree, out = _nodes(mat)
    color = _attribute(tree, "displayColor", -400, -160)
    opacity = _attribute(tree, "displayOpacity", -400, 40)
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.location = (200, -160)
    tree.links.new(color.outputs["Color"], diffuse.inputs["Color"])
    density = tree.nodes.new("ShaderNodeMath")
    density.operation = "MULTIPLY"
    density.inputs[1].default_value = SMOKE_DENSITY
    density.location = (0, 40)
    tree.links.new(opacity.outputs["Fac"], density.inputs[0])
    alpha = tree.nodes.new("ShaderNodeMath")
    alpha.operation = "MULTIPLY"
    alpha.location = (200, 120)
    tree.links.new(density.outputs[0], alpha.inputs[0])
    tree.links.new(_edge_fade(tree, SMOKE_EDGE_POWER, -400, 260), alpha.inputs[1])
    clear = tree.nodes.new("ShaderNodeBsdfTransparent")
    clear.location = (200, -20)
    mix = tree.nodes.new("ShaderNodeMixShader")
    mix.location = (400, 0)
    tree.links.new(alpha.outputs[0], mix.inputs["Fac"])
    tree.links.new(clear.outputs[0], mix.inputs[1])
    tree.links.new(diffuse.outputs[0], mix.inputs[2])
    tree.links.new(mix.outputs[0], out.inputs["Surface"])
    return mat


def burnt_material():
    """The mesh's look where the importer made none: Principled, base colour displayColor,
    emission burn:emission at strength 1 (the cache's glow is already linear HDR)."""
    mat = bpy.data.materials.new(BURNT_MATERIAL)
    tree, out = _nodes(mat)
    surface = tree.nodes.new("ShaderNodeBsdfPrincipled")
    surface.location = (200, 0)
    tree.links.new(_attribute(tree, "displayColor", -200, 100).outputs["Color"],
                   surface.inputs["Base Color"])
    tree.links.new(_attribute(tree, EMISSION, -200, -100).outputs["Color"],
                   surface.inputs["Emission Color"])
    surface.inputs["Emission Strength"].default_value = 1.0
    tree.links.new(surface.outputs[0], out.inputs["Surface"])
    return mat


PARTICLE_GROUP = "burnbake particles"


def particle_nodes(ob, mat):
    """Append to point cloud ``ob`` a geometry-nodes modifier that sets ``mat`` on what the
    cache gives each frame (the importer's cache modifier makes a new point cloud every frame,
    which does not keep the object's material slots) and joins one invisible point to it
    (radius 1e-9, its attributes 0: no glow, no opacity), as Cycles 5.0 fails on an empty
    point cloud, which FirePoints and SmokePoints are before the fire starts."""
    tree = bpy.data.node_groups.get(PARTICLE_GROUP)
    if tree is None:
        tree = bpy.data.node_groups.new(PARTICLE_GROUP, "GeometryNodeTree")
        tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
        tree.interface.new_socket("Material", in_out="INPUT", socket_type="NodeSocketMaterial")
        tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
        given = tree.nodes.new("NodeGroupInput")
        result = tree.nodes.new("NodeGroupOutput")
        point = tree.nodes.new("GeometryNodePoints")
        point.inputs["Count"].default_value = 1
        point.inputs["Radius"].default_value = 1e-9
        join = tree.nodes.new("GeometryNodeJoinGeometry")
        tree.links.new(given.outputs["Geometry"], join.inputs[0])
        tree.links.new(point.outputs[0], join.inputs[0])
        material = tree.nodes.new("GeometryNodeSetMaterial")
        tree.links.new(join.outputs[0], material.inputs["Geometry"])
        tree.links.new(given.outputs["Material"], material.inputs["Material"])
        tree.links.new(material.outputs[0], result.inputs[0])
    modifier = ob.modifiers.new(PARTICLE_GROUP, "NODES")
    modifier.node_group = tree
    socket = next(item for item in tree.interface.items_tree
                  if getattr(item, "socket_type", "") == "NodeSocketMaterial")
    modifier[socket.identifier] = mat


def _assign(ob, mat):
    ob.data.materials.clear()
    ob.data.materials.append(mat)


def _has_attribute(ob, name, scene):
    """Whether ``name`` is on ob's evaluated data at any of a few frames across the range
    (a point cloud is empty, without attributes, where nothing is alive)."""
    here = scene.frame_current
    span = max(scene.frame_end - scene.frame_start, 1)
    try:
        for k in range(9):
            scene.frame_set(scene.frame_start + span * k // 8)
            data = ob.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
            if name in getattr(data, "attributes", {}):
                return True
        return False
    finally:
        scene.frame_set(here)


def _world_box(ob):
    corners = [ob.matrix_world @ Vector(c) for c in ob.bound_box]
    lo = Vector([min(c[i] for c in corners) for i in range(3)])
    hi = Vector([max(c[i] for c in corners) for i in range(3)])
    return lo, hi


def add_stage(scene, mesh_ob, elevation=20.0, fov=40.0, margin=1.3):
    """A camera looking at the mesh (at the current frame) from the front and ``elevation``
    degrees up, a sun from the front left, a grey ground at the mesh's lowest point, a dim
    sky and the Standard view transform a stop down: the preview's set, for a first render."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    lo, hi = _world_box(mesh_ob.evaluated_get(depsgraph))
    centre = (lo + hi) / 2
    radius = max((hi - lo).length / 2, 1e-6)
    el = math.radians(elevation)
    distance = margin * radius / math.sin(math.radians(fov) / 2)
    cam_data = bpy.data.cameras.new("burnbake Camera")
    cam_data.angle = math.radians(fov)
    cam_data.clip_start = distance * 1e-3
    cam_data.clip_end = distance * 100
    cam = bpy.data.objects.new("burnbake Camera", cam_data)
    cam.location = centre + Vector((0.0, -math.cos(el), math.sin(el))) * distance
    cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(cam)
    scene.camera = cam
    sun_data = bpy.data.lights.new("burnbake Key", "SUN")
    sun_data.energy = 3.0
    sun_data.angle = math.radians(3.0)
    sun = bpy.data.objects.new("burnbake Key", sun_data)
    sun.rotation_euler = (math.radians(45.0), 0.0, math.radians(-35.0))
    scene.collection.objects.link(sun)
    bpy.ops.mesh.primitive_plane_add(size=radius * 40, location=(centre.x, centre.y, lo.z))
    ground = bpy.context.active_object
    ground.name = "burnbake Ground"
    ground.pass_index = PASS_GROUND
    grey = bpy.data.materials.new("burnbake Ground")
    tree, out = _nodes(grey)
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (0.25, 0.25, 0.25, 1.0)
    tree.links.new(diffuse.outputs[0], out.inputs["Surface"])
    _assign(ground, grey)
    # the flames are HDR (luminance up to ~15): AgX, Blender's default, turns such an orange
    # pink-white; the standard curve a stop down keeps fire orange and yellow
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.exposure = -1.0
    world = scene.world or bpy.data.worlds.new("burnbake World")
    scene.world = world
    world.use_nodes = True
    background = world.node_tree.nodes.get("Background")
    if background is not None:
        background.inputs["Color"].default_value = (0.03, 0.035, 0.045, 1.0)
        background.inputs["Strength"].default_value = 1.0
    return cam


def setup_burnbake_objects(scene, objects):
    """Give the imported cache's objects their materials; returns {object name: material}."""
    done = {}
    for ob in objects:
        base = ob.name.split(".")[0]
        if ob.type == "POINTCLOUD" and base == FIRE_POINTS:
            mat = fire_material(_has_attribute(ob, EMISSION, scene)
                                or not _has_attribute(ob, TEMPERATURE, scene))
            _assign(ob, mat)
            particle_nodes(ob, mat)
            ob.visible_shadow = False  # flames are light, they do not shade the wood
            ob.pass_index = PASS_FIRE
        elif ob.type == "POINTCLOUD" and base == SMOKE_POINTS:
            mat = smoke_material()
            _assign(ob, mat)
            particle_nodes(ob, mat)
            ob.pass_index = PASS_SMOKE
        elif ob.type == "MESH" and base == MESH:
            if not ob.data.materials or ob.data.materials[0] is None:
                _assign(ob, burnt_material())
            ob.pass_index = PASS_MESH
        else:
            continue
        done[ob.name] = ob.data.materials[0].name
    cycles = getattr(scene, "cycles", None)
    if cycles is not None and done:
        cycles.transparent_max_bounces = max(cycles.transparent_max_bounces,
                                             TRANSPARENT_BOUNCES)
    return done


def import_cache(context, filepath, stage=False):
    """Blender's USD import of ``filepath``, then the materials (and the stage)."""
    before = set(bpy.data.objects)
    result = bpy.ops.wm.usd_import(filepath=filepath, import_proxy=False)
    if "FINISHED" not in result:
        raise RuntimeError(f"the USD import of {filepath} failed")
    scene = context.scene
    new = [ob for ob in bpy.data.objects if ob not in before]
    done = setup_burnbake_objects(scene, new)
    mesh = next((ob for ob in new if ob.type == "MESH" and ob.name.split(".")[0] == MESH), None)
    if stage and mesh is not None:
        add_stage(scene, mesh)
    return done


class ImportBurnbakeCache(bpy.types.Operator, ImportHelper):
    """Import a burnbake cache (USD) with fire, smoke and burnt materials"""

    bl_idname = "import_scene.burnbake_cache"
    bl_label = "Import burnbake cache"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".usdc"
    filter_glob: StringProperty(default="*.usd;*.usdc;*.usda", options={"HIDDEN"})
    add_stage: BoolProperty(
        name="Camera, light and ground",
        description="Also add a camera framing the object, a key light and a ground",
        default=False)

    def execute(self, context):
        try:
            done = import_cache(context, self.filepath, self.add_stage)
        except RuntimeError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if not done:
            self.report({"WARNING"}, "no burnbake Mesh, FirePoints or SmokePoints in the file")
        return {"FINISHED"}


def menu_import(self, context):
    self.layout.operator(ImportBurnbakeCache.bl_idname, text="burnbake cache (.usd, .usdc)")


def register():
    bpy.utils.register_class(ImportBurnbakeCache)
    bpy.types.TOPBAR_MT_file_import.append(menu_import)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    bpy.utils.unregister_class(ImportBurnbakeCache)


if __name__ == "__main__":
    register()
