# A batch of the shipped meshes with several presets:
#   burnbake batch examples/batch.yaml --junit junit.xml
# Paths are relative to this file; outputs land in examples/out/ (created; must stay inside
# examples/ unless --output-root says otherwise). A second run bakes only what changed.
defaults:
  frames: "1:48"            # two seconds at 24 fps; a job may set its own
  fps: 24
  seed: 1
jobs:
  - name: crate-wood
    mesh: crate.obj
    preset: wood
    output: out/crate_wood.usdc
  - name: crate-iron-braces          # a preset file, relative to this manifest
    mesh: crate.obj
    preset: crate_iron_braces.yaml
    output: out/crate_iron_braces.usdc
  - name: crate-paper-fast
    mesh: crate.obj
    preset: paper
    overrides: {heat.spread_speed: 0.4, particles.smoke.count: 600}
    output: out/crate_paper.usdc
  - name: logpile-wood-lit-at-one-end
    mesh: logpile.obj
    preset: wood
    ignite: [[-0.4, 0.1, 0.0]]
    overrides: {heat.spread_speed: 0.1}
    output: out/logpile_wood.usdc
  - name: logpile-charcoal-creeping
    mesh: logpile.obj
    preset: charcoal
    overrides: {heat.metric: surface}
    frames: "1:72"
    output: out/logpile_charcoal.usdc
