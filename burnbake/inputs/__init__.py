"""What comes in: the triangle mesh (read, welded, checked, wound outward) and the preset
(YAML, validated, overrides applied)."""
