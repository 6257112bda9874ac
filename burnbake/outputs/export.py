"""``burnbake export``: a cache into what engines import: a VAT folder (vat/) or Alembic (abc/).

    report = burnbake.export("crate.usdc", to="vat", output="crate.vat")   # ExportReport

Bad input is an InputError naming the flag or file (exit 2), raised before anything is
written; the output appears whole or not at all.
"""

from __future__ import annotations

import pathlib
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

from burnbake.base.errors import InputError

TARGETS = ("vat", "abc")
ALEMBIC_EXTRA = 'needs the alembic extra (pip install "burnbake[alembic]")'


@dataclass
class ExportReport:
    """What an export wrote. files: every file written (a VAT folder's, or the one .abc);
    bytes: their total size; cache_bytes: the cache's size, for comparison; frames: the cache
    frames exported, in order; seconds: the whole export."""

    cache: str
    to: str
    output: str
    frames: list[int]
    layers: list[str]
    precision: str | None
    files: list[str] = field(default_factory=list)
    bytes: int = 0
    cache_bytes: int = 0
    seconds: float = 0.0
    inputs_hash: str | None = None

    @property
    def ratio(self) -> float:
        """The export's bytes over the cache's."""
        return self.bytes / self.cache_bytes if self.cache_bytes else 0.0

    def to_json(self) -> dict:
        return {**asdict(self), "ratio": round(self.ratio, 6)}


def _alembic_writer():
    try:
        from burnbake.outputs.abc import write_alembic
    except ModuleNotFoundError as e:
        # this module, or the bindings it imports (alembic3d installs `alembic` and `imath`)
        if (e.name or "").split(".")[0] in ("alembic", "imath", "imathnumpy") or \
                (e.name or "").startswith("burnbake.outputs.abc"):
            raise InputError("--to abc", ALEMBIC_EXTRA) from None
        raise
    except ImportError as e:  # the module is there but not its writer yet
        if "write_alembic" in str(e):
            raise InputError("--to abc", ALEMBIC_EXTRA) from None
        raise
    return write_alembic


def export(cache, *, to: str = "vat", output, frames=None, max_width: int = 4096,
           precision: str = "half", layers="mesh,fire,smoke",
           progress: Callable[[str], None] | None = None) -> ExportReport:
    """Export ``cache`` (a burnbake .usdc) ``to`` "vat" (a folder at ``output``) or "abc" (an
    Alembic file at ``output``).

    frames: a FrameSpec ("1:240x2", a list) or None (every frame); layers: of mesh, fire,
    smoke (a comma string or a sequence); max_width, precision: the VAT's (half, float,
    png16). progress: called with a line of text per stage.
    """
    from burnbake.outputs.usd.reader import CacheReader
    from burnbake.preview.spec import parse_frame_spec, parse_layers

    t0 = time.perf_counter()
    if to not in TARGETS:
        raise InputError("--to", f"expected one of {', '.join(TARGETS)}, got {to!r}")
    if output is None or not str(output).strip():
        raise InputError("--output", "expected a path, got nothing")
    output = pathlib.Path(output)
    if to == "vat":
        from burnbake.outputs.vat.export import check_options

        check_options(max_width, precision)
    else:
        if output.suffix.lower() != ".abc":
            raise InputError("--output", f"expected an .abc file name, got {str(output)!r}")
        write_alembic = _alembic_writer()
    layer_list = parse_layers(layers)
    reader = CacheReader(cache)
    frame_list = parse_frame_spec(frames, reader.frames)
    report = ExportReport(cache=str(cache), to=to, output=str(output), frames=frame_list,
                          layers=list(layer_list), precision=precision if to == "vat" else None,
                          cache_bytes=pathlib.Path(cache).stat().st_size,
                          inputs_hash=reader.metadata.get("inputs_hash"))
    if to == "vat":
        from burnbake.outputs.vat.export import write_vat

        files = write_vat(cache, output, frames=frame_list, layers=layer_list,
                          max_width=max_width, precision=precision, progress=progress,
                          reader=reader)
    else:
        if not output.parent.is_dir():
            raise InputError("--output", f"expected a path in an existing folder, got "
                                         f"{str(output)!r}")
        del reader  # the writer opens the cache itself
        write_alembic(str(cache), str(output), frames=frame_list, layers=layer_list,
                      progress=None)
        files = [output]
    report.files = [str(p) for p in files]
    report.bytes = sum(p.stat().st_size for p in files)
    report.seconds = round(time.perf_counter() - t0, 3)
    return report
