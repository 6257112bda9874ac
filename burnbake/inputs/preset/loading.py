"""Loading presets: names (the studio search path, then the built-ins) and paths, ``extends``
chains, --set overrides, and the public load / dump / list / warn functions (the YAML reader is
yaml_reader, validation errors turned into one line are messages).

Where a NAME is looked for: each folder of BURNBAKE_PRESET_PATH in order (NAME.yaml, then
NAME.yml), then the built-ins. ``extends: NAME|PATH`` starts a preset from another one (a PATH
is relative to the extending file); the child's keys replace the parent's, mappings merged key
by key, lists (regions, sources, colours) replaced whole; ``name`` is never inherited.
"""

import difflib
import os
import re
from importlib import resources
from pathlib import Path
from typing import Any, Sequence

import yaml
from pydantic import ValidationError

from burnbake.base import config
from burnbake.base.errors import InputError

from burnbake.inputs.preset.messages import _dotted, _to_input_error
from burnbake.inputs.preset.schema import Preset, _fmt, _kind
from burnbake.inputs.preset.yaml_reader import _parse_yaml, _tree_copy

# Cells along one OBB axis at most (MODEL §5): 64³ blocks is already more than a game asks for,
# and block_size is capped to it (preset_warnings says when).
_MAX_CELLS = 64
_PRESET_SUFFIXES = (".yaml", ".yml")


# --------------------------------------------------------------------------------------------
# Reading a spec


def builtin_presets() -> list[str]:
    """Names of the built-in presets, sorted."""
    root = resources.files("burnbake.presets")
    return sorted(p.name[: -len(".yaml")] for p in root.iterdir() if p.name.endswith(".yaml"))


PRESET_PATH_VAR = "BURNBAKE_PRESET_PATH"
BUILTIN = "built-in"  # the source of a built-in preset, as `presets list` shows it


def preset_folders() -> list[Path]:
    """The folders of BURNBAKE_PRESET_PATH (os.pathsep-separated), in search order."""
    return [Path(p) for p in os.environ.get(PRESET_PATH_VAR, "").split(os.pathsep) if p.strip()]


def _studio_file(name: str, after: "Path | None" = None) -> "Path | None":
    """The first NAME.yaml / NAME.yml in the search path; with ``after`` (the resolved file
    whose ``extends`` names it), the first one after that file in the search order, so a
    studio wood.yaml that says ``extends: wood`` builds on the next wood down (a shared
    folder's, else the built-in), never on itself."""
    candidates = [folder / f"{name}{suffix}" for folder in preset_folders()
                  for suffix in _PRESET_SUFFIXES]
    candidates = [c for c in candidates if c.is_file()]
    resolved = [c.resolve() for c in candidates]
    if after is not None and after in resolved:
        candidates = candidates[resolved.index(after) + 1:]
    return candidates[0] if candidates else None


class _Builtin(str):
    """A built-in preset's name, not looked up in the search path (`presets list` loads each)."""

    @property
    def name(self) -> str:
        return str.__str__(self)


def _is_name(spec) -> bool:
    """A bare preset name (looked up), as opposed to a path to a file."""
    text = str(spec)
    return (isinstance(spec, str) and bool(text) and "/" not in text and "\\" not in text
            and Path(text).suffix.lower() not in _PRESET_SUFFIXES)


def _size_text(n: int) -> str:
    return f"{n >> 20} MiB" if n and n % (1 << 20) == 0 else f"{n} bytes"


def _too_big(where: str, size: int | None) -> InputError:
    got = f"{size / (1 << 20):.1f} MiB ({size} bytes)" if size is not None else "more"
    return InputError(where, f"expected a preset of at most {_size_text(config.MAX_PRESET_BYTES)}, got {got}")


def _read_spec(spec: "str | Path", after: "Path | None" = None) -> tuple[str, str, str, Any]:
    """(label for messages, default name, text, identity). identity is ("built-in", name) or
    the resolved file path: what an ``extends`` cycle is detected by. A name is looked up in
    the search path (after the file ``after``, see _studio_file), then among the built-ins."""
    names = builtin_presets()
    limit = config.MAX_PRESET_BYTES
    if isinstance(spec, _Builtin):
        spec = spec.name  # a built-in by name, whatever the search path holds
    elif _is_name(spec):
        spec = _studio_file(spec, after) or spec
    if isinstance(spec, str) and spec in names:
        label = f"{spec}.yaml"
        data = (resources.files("burnbake.presets") / label).read_bytes()
        if len(data) > limit:
            raise _too_big(label, len(data))
        stem = spec
        identity: Any = (BUILTIN, spec)
    else:
        label = str(spec)
        path = Path(spec)
        if not path.exists():
            if path.suffix.lower() in _PRESET_SUFFIXES or "/" in label or "\\" in label:
                raise InputError(label, "expected an existing preset file, got no such file")
            close = difflib.get_close_matches(label, names + _studio_names(), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            where = f" in {PRESET_PATH_VAR} or" if preset_folders() else ""
            raise InputError(
                label, f"unknown preset{hint}: expected a preset name{where} among the "
                f"built-ins ({', '.join(names)}), or a path to a .yaml/.yml file"
            )
        if path.is_dir():
            raise InputError(label, "expected a .yaml/.yml preset file, got a folder")
        if not path.is_file():  # a FIFO or a device: opening it could block forever
            raise InputError(label, "expected a regular .yaml/.yml preset file, got a FIFO, "
                                    "socket or device")
        if path.suffix.lower() not in _PRESET_SUFFIXES:
            raise InputError(label, f"expected a .yaml/.yml preset file, got '{path.suffix or path.name}'")
        try:
            size = path.stat().st_size
            if size > limit:
                raise _too_big(label, size)
            with open(path, "rb") as f:
                data = f.read(limit + 1)  # the file may have grown, or not be a regular file
        except OSError as e:
            raise InputError(label, f"expected a readable file, got {e.strerror or e}") from None
        if len(data) > limit:
            raise _too_big(label, None)
        stem = path.stem
        identity = path.resolve()
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise InputError(label, f"expected UTF-8 text, got an undecodable byte at offset {e.start}") from None
    return label, stem, text, identity


def _studio_names() -> list[str]:
    """The preset names the search path offers (for did-you-mean and `presets list`)."""
    found = []
    for folder in preset_folders():
        if folder.is_dir():
            found += [p.stem for p in sorted(folder.iterdir())
                      if p.suffix.lower() in _PRESET_SUFFIXES and p.is_file()]
    return list(dict.fromkeys(found))


# --------------------------------------------------------------------------------------------
# extends: a preset built on another


class _Layer:
    """One preset file of an extends chain: its label, its own raw keys (without extends)."""

    def __init__(self, label: str, raw: dict):
        self.label = label
        self.raw = raw


def _read_raw(spec, after=None) -> tuple[str, str, Any, dict]:
    """(label, stem, identity, raw mapping) of one preset file, ``extends`` still in it."""
    label, stem, text, identity = _read_spec(spec, after)
    raw = _parse_yaml(text, label)
    if raw is None or raw == {}:  # a typo'd path to a blank file would bake the defaults
        raise InputError(label, "expected preset keys or an extends, got a file that says "
                                "nothing (empty, or comments only)")
    if not isinstance(raw, dict):
        raise InputError(label, f"expected a mapping of preset keys at the top level, got {_kind(raw)}")
    return label, stem, identity, _tree_copy(raw)


def _parent_spec(value, label: str, identity):
    """What an ``extends`` value names: a NAME as is, a PATH relative to the extending file
    (joined to the path the file was reached by, so messages show paths as the user gave them)."""
    if not isinstance(value, str) or not value.strip():
        raise InputError(f"{label}: extends",
                         f"expected a preset name or a path to a .yaml/.yml file, got {_fmt(value)}")
    value = value.strip()
    if _is_name(value):
        return value
    path = Path(value).expanduser()
    if not path.is_absolute():
        if not isinstance(identity, Path):
            raise InputError(f"{label}: extends", f"a built-in preset cannot extend a relative path, got {_fmt(value)}")
        path = Path(label).parent / path
    return path


def _chain(spec) -> tuple[str, str, list[_Layer]]:
    """The extends chain from ``spec`` up: (label, stem of ``spec``, layers child first)."""
    label, stem, identity, raw = _read_raw(spec)
    layers = [_Layer(label, raw)]
    seen = [(identity, label)]
    while "extends" in raw:
        parent = _parent_spec(raw.pop("extends"), layers[-1].label, identity)
        if len(layers) > config.MAX_PRESET_EXTENDS:
            raise InputError(f"{label}: extends", f"expected a chain of at most "
                             f"{config.MAX_PRESET_EXTENDS} presets, got more")
        # a NAME is looked for after the file naming it: a studio wood.yaml may extend wood
        after = identity if isinstance(identity, Path) and isinstance(parent, str) else None
        parent_label, _, identity, raw = _read_raw(parent, after)
        if any(identity == known for known, _ in seen):
            cycle = " -> ".join([lab for _, lab in seen] + [parent_label])
            raise InputError(f"{label}: extends", f"expected a chain without cycles, got {cycle}")
        seen.append((identity, parent_label))
        layers.append(_Layer(parent_label, raw))
    return label, stem, layers


def _merge(base: dict, child: dict) -> dict:
    """``child`` over ``base``: mappings merged key by key, anything else replaced; setting one
    of a pair (burn_time / flammability, ...) drops the other from ``base``."""
    out = dict(base)
    for key, value in child.items():
        partner = _PAIRS.get(key)
        if partner is not None and value is not None and partner not in child:
            out.pop(partner, None)
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _owner(loc: Sequence[Any], layers: list[_Layer]) -> str:
    """The label of the first layer (child first) that sets the key at ``loc``: where an error
    found in the merged preset was written."""
    for layer in layers:
        node: Any = layer.raw
        for part in loc:
            if isinstance(node, dict) and part in node:
                node = node[part]
            elif isinstance(node, list) and isinstance(part, int) and part < len(node):
                node = node[part]
            else:
                break
        else:
            return layer.label
    return layers[0].label


# --------------------------------------------------------------------------------------------
# --set overrides

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")
_PAIRS = {"burn_time": "flammability", "flammability": "burn_time",
          "spread_speed": "delta_r", "delta_r": "spread_speed",
          "blocks": "block_size", "block_size": "blocks"}


def _parse_key(key: str) -> tuple | None:
    parts: list[Any] = []
    for seg in key.split("."):
        m = _SEGMENT.match(seg)
        if not m:
            return None
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(parts)


def _apply_override(raw: dict, item: str, done: list[tuple]) -> tuple:
    """Set one ``key.path=value`` in ``raw``; returns the path. ``done``: earlier overrides' paths."""
    if not isinstance(item, str) or "=" not in item:
        raise InputError("--set", f"expected key.path=value, got {_fmt(item)}")
    key, text = item.split("=", 1)
    key = key.strip()
    path = _parse_key(key)
    if not path:
        raise InputError(
            "--set", f"expected key.path=value with a dotted key like heat.spread_speed, got {_fmt(item)}"
        )
    where = f"--set {_dotted(path)}"
    value = _tree_copy(_parse_yaml(text, where))

    node: Any = raw
    for i, part in enumerate(path[:-1]):
        nxt = path[i + 1]
        here = _dotted(path[: i + 1])
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                n = len(node) if isinstance(node, list) else 0
                raise InputError(where, f"{_dotted(path[:i])} has {n} entries, expected an index below {n}, got {part}")
            child = node[part]
        else:
            if not isinstance(node, dict):
                raise InputError(where, f"{_dotted(path[:i]) or 'the preset'} is not a mapping")
            child = node.get(part)
            if child is None:
                child = [] if isinstance(nxt, int) else {}
                node[part] = child
        if isinstance(nxt, int) and not isinstance(child, list):
            raise InputError(where, f"expected {here} to be a list, got {_kind(child)}")
        if isinstance(nxt, str) and not isinstance(child, dict):
            raise InputError(where, f"expected {here} to be a mapping, got {_kind(child)}")
        node = child

    last = path[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            n = len(node) if isinstance(node, list) else 0
            raise InputError(where, f"{_dotted(path[:-1])} has {n} entries, expected an index below {n}, got {last}")
        node[last] = value
    else:
        node[last] = value
        partner = _PAIRS.get(last)
        if partner is not None and value is not None and node.get(partner) is not None:
            partner_path = path[:-1] + (partner,)
            if partner_path in done:
                raise InputError(
                    where, f"expected only one of --set {_dotted(path)} and --set {_dotted(partner_path)}, got both"
                )
            del node[partner]  # the override wins over the file's choice of the pair
    return path


# --------------------------------------------------------------------------------------------
# Public: load, dump, list, warn


def load_preset(spec: "str | Path", overrides: Sequence[str] = ()) -> Preset:
    """Load a built-in preset by name (wood, paper, …) or a .yaml/.yml file, then apply ``--set``
    overrides (``key.path=value``, value parsed as YAML) and validate.

    Raises InputError (one line naming the file and key) for anything it cannot use.
    """
    if isinstance(overrides, str):
        overrides = (overrides,)
    label, stem, layers = _chain(spec)
    raw: dict = {}
    for layer in reversed(layers):  # the root of the chain first, the file asked for last
        own = {k: v for k, v in layer.raw.items() if k != "name"}  # a name is never inherited
        raw = _merge(raw, own)
    if "name" in layers[0].raw:
        raw["name"] = layers[0].raw["name"]
    raw = _tree_copy(raw)
    done: list[tuple] = []
    for item in overrides:
        done.append(_apply_override(raw, item, done))
    raw.setdefault("name", stem)
    try:
        preset = Preset.model_validate(raw)
    except ValidationError as e:
        loc = tuple(e.errors(include_url=False)[0]["loc"])
        raise _to_input_error(e, _owner(loc, layers), done) from None
    except RecursionError:
        raise InputError(label, "expected a preset nested at most a few levels deep") from None
    preset._source = label
    return preset


class _Dumper(yaml.SafeDumper):
    pass


def _represent_list(dumper, data):
    flow = all(not isinstance(x, (dict, list)) for x in data)  # [x, y, z] on one line
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _represent_list)


def preset_yaml(preset: Preset) -> str:
    """The full resolved preset as YAML, defaults included; load_preset of it gives an equal Preset."""
    data = preset.model_dump(mode="json")
    # Region keys that are unset are left out (null would read the same; this is easier to read).
    data["regions"] = [
        {k: ({sk: sv for sk, sv in v.items() if sv is not None} if k == "set" else v)
         for k, v in region.items() if v is not None}
        for region in data["regions"]
    ]
    header = (
        f"# burnbake preset '{preset.name}', resolved: every value explicit\n"
        f"# sha256 {preset.hash()}\n"
    )
    return header + yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100)


def list_presets() -> list[tuple[str, str]]:
    """(name, description) of each built-in preset, sorted by name."""
    return [(p.name, p.description) for p in (load_preset(n) for n in builtin_presets())]


def preset_catalog() -> list[dict]:
    """Every preset a NAME can reach, in search order: the BURNBAKE_PRESET_PATH folders' files,
    then the built-ins. Each: name, source (the file, or "built-in"), description (or, for a
    file that does not load, "error: ..."), hidden_by (the source that a NAME reaches first,
    when that is another one; else None)."""
    entries = []
    for folder in preset_folders():
        if folder.is_dir():
            entries += [(p.stem, p) for p in sorted(folder.iterdir())
                        if p.suffix.lower() in _PRESET_SUFFIXES and p.is_file()]
    entries += [(name, BUILTIN) for name in builtin_presets()]
    first: dict[str, str] = {}
    out = []
    for name, source in entries:
        try:
            description = load_preset(source if source != BUILTIN else _Builtin(name)).description
        except InputError as e:
            description = f"error: {e}"
        shown = str(source)
        out.append({"name": name, "source": shown, "description": description,
                    "hidden_by": first.get(name)})
        first.setdefault(name, shown)
    return out


def preset_warnings(preset: Preset, mesh: Any = None) -> list[str]:
    """One-line warnings about settings that are legal but probably not meant. With ``mesh``,
    absolute-unit settings are checked against its size too."""
    out: list[str] = []
    src = preset.source
    heat = preset.heat
    a = heat.irregularity.amplitude
    psi_rel = heat.heat_index if preset.units == "relative" else (
        heat.heat_index * float(mesh.diagonal) ** 2 if mesh is not None else None
    )
    if psi_rel is not None and a > 0:
        scaled = "" if preset.units == "relative" else f" (ψ·D² = {psi_rel:.3g} on this mesh)"
        if psi_rel < 2 * a:
            out.append(
                f"{src}: heat.heat_index: {heat.heat_index:g}{scaled} is below 2 × heat.irregularity.amplitude "
                f"({2 * a:g}): the front would not follow distance at all"
            )
        elif psi_rel < 8 * a:
            out.append(
                f"{src}: heat.heat_index: {heat.heat_index:g}{scaled} is below 8 × heat.irregularity.amplitude "
                f"({8 * a:g}): the irregular term (up to 2A) outweighs distance over much of the object, so the "
                "front stops following distance; raise heat_index or lower amplitude (MODEL §2)"
            )
    if preset.units == "relative":
        for i, s in enumerate(heat.sources):
            if any(c < 0 or c > 1 for c in s):
                out.append(
                    f"{src}: heat.sources[{i}]: {_fmt(list(s))} lies outside the bounding box (fractions 0..1 "
                    "per axis); it snaps to the nearest vertex"
                )
    if heat.spread == "multi" and heat.spawn.max_sources <= max(1, len(heat.sources)):
        out.append(
            f"{src}: heat.spawn.max_sources: {heat.spawn.max_sources} with spread: multi leaves no room for "
            "new sources"
        )
    st = preset.structure
    if st.enabled and st.block_size is not None:
        # No OBB extent exceeds D, so D / block_size bounds the cells along every axis. Relative
        # units need no mesh: D / (block_size·D).
        d = 1.0 if preset.units == "relative" else (float(mesh.diagonal) if mesh is not None else None)
        if d is not None and d / st.block_size > _MAX_CELLS:
            on = "" if preset.units == "relative" else f" on this mesh (D = {d:.3g})"
            out.append(
                f"{src}: structure.block_size: {st.block_size:g}{on} gives up to {d / st.block_size:.3g} "
                f"cells along an axis; any axis over {_MAX_CELLS} is capped at {_MAX_CELLS} (larger cells there)"
            )
    return out


