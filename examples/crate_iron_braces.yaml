# A wooden crate whose diagonal braces are iron: a preset with a region, for examples/crate.obj.
#
#   burnbake bake examples/crate.obj --preset examples/crate_iron_braces.yaml --output crate.usdc
#
# Everything not named here comes from the defaults (`burnbake presets show` this file to see
# them all). The region selects the faces of the OBJ object "braces" and makes them INERT: they
# heat, glow and sag a little, but never burn.
name: crate_iron_braces
description: "Wooden crate with iron braces (a region example)"
heat:
  spread: multi            # new heat sources where the fire has taken hold
  spread_speed: 0.08       # D/s: a little slower than wood, so the braces glow for a while
  irregularity:
    frequency: 6.0         # coherent noise: the front advances in lobes
burn:
  burn_time: 3.0           # s
deform:
  displacement_scale: 0.7
  density: 0.8
  meltability: 0.006
regions:
  - name: iron braces
    material: braces       # an OBJ object / group / material name (fnmatch patterns work)
    set:
      burn_time: 0         # no fuel: INERT
      meltability: 0.002   # iron barely sags
