"""Render a burnbake cache in Blender through the burnbake add-on, as a user would (headless).

    python examples/blender_render.py bunny.usdc --addon burnbake_cache.py --frame 100 \\
        --output render.exr [--png render.png] [--size 256] [--samples 16]

Run it with a Python that has `bpy` (see examples/blender_import.py). It installs and enables
the add-on from its file (Edit > Preferences > Add-ons > Install from Disk does the same; set
BLENDER_USER_RESOURCES to keep it out of your own Blender's folders), runs File > Import >
burnbake cache with a camera, a key light and a ground, and renders the frame with Cycles on
the CPU to a multilayer EXR with the object-index pass (FirePoints 1, SmokePoints 2, Mesh 3,
the ground 4), and a PNG as a viewer sees it. It prints, as JSON, what each object got: its
type, its material and the attributes that material's nodes read.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys


def _format(scene, png=False):
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):  # Blender 5: still images are a media type
        settings.media_type = "IMAGE"
    settings.file_format = "PNG" if png else "OPEN_EXR"
    settings.color_depth = "8" if png else "32"
    settings.color_mode = "RGB" if png else "RGBA"


def render(scene, path):
    """Render the current frame to ``path``, a float RGBA EXR (linear)."""
    import bpy

    _format(scene)
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cache")
    ap.add_argument("--addon", required=True, help="the add-on file (burnbake blender-addon)")
    ap.add_argument("--frame", type=int, default=100)
    ap.add_argument("--output", required=True, help="the .exr to write (linear RGBA)")
    ap.add_argument("--png", default=None, help="also a tone-mapped .png")
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--samples", type=int, default=16)
    args = ap.parse_args(argv)

    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon = pathlib.Path(args.addon)
    bpy.ops.preferences.addon_install(filepath=str(addon.resolve()), overwrite=True)
    bpy.ops.preferences.addon_enable(module=addon.stem)
    result = bpy.ops.import_scene.burnbake_cache(filepath=str(pathlib.Path(args.cache).resolve()),
                                                 add_stage=True)
    if "FINISHED" not in result:
        print(f"the import returned {result}", file=sys.stderr)
        return 1
    scene = bpy.context.scene
    scene.frame_set(args.frame)
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = args.samples
    scene.cycles.use_denoising = False
    scene.render.resolution_x = scene.render.resolution_y = args.size
    scene.render.resolution_percentage = 100
    out = {"blender": bpy.app.version_string, "frame": args.frame, "objects": {}}
    for ob in scene.objects:
        mats = [m for m in getattr(ob.data, "materials", []) if m is not None]
        reads = sorted({n.attribute_name for m in mats if m.node_tree
                        for n in m.node_tree.nodes if n.bl_idname == "ShaderNodeAttribute"})
        out["objects"][ob.name] = {"type": ob.type, "materials": [m.name for m in mats],
                                   "reads": reads}
    target = pathlib.Path(args.output).resolve()
    render(scene, target)
    if args.png:  # the same render, through the view transform
        _format(scene, png=True)
        bpy.data.images["Render Result"].save_render(str(pathlib.Path(args.png).resolve()),
                                                     scene=scene)
    # the masks: each of these alone, everything else a holdout (it hides what is behind it
    # and leaves alpha 0), over a transparent film: its alpha is where it shows in the render
    out["masks"] = {}
    scene.render.film_transparent = True
    for name, prefix in (("fire", "FirePoints"), ("ground", "burnbake Ground")):
        keep = [ob for ob in scene.objects if ob.name.startswith(prefix)]
        meshes = [ob for ob in scene.objects if ob not in keep and ob.type == "MESH"]
        clouds = [ob for ob in scene.objects if ob not in keep and ob.type == "POINTCLOUD"]
        for ob in meshes:
            ob.is_holdout = True
        for ob in clouds:  # the other particles are left out (smoke is a haze over the fire)
            ob.hide_render = True
        path = target.with_name(f"{target.stem}.{name}.exr")
        render(scene, path)
        out["masks"][name] = str(path)
        for ob in meshes:
            ob.is_holdout = False
        for ob in clouds:
            ob.hide_render = False
    scene.render.film_transparent = False
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else None))
