"""The click application, installed as burnbake.cli (a thin layer over burnbake's Python API)."""
