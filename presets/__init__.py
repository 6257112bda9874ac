"""Built-in presets (YAML files beside this module), installed inside the burnbake package."""
