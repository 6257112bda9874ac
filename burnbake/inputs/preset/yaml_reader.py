"""The YAML under presets and manifests: a safe loader with limits (aliases, values, depth,
duplicate and non-text keys refused), a parse that turns every YAML error into one line, and a
copy that shares nothing (YAML aliases share; an override must not edit both)."""

import re
from typing import Any

import yaml

from burnbake.base import config
from burnbake.base.errors import InputError

from burnbake.inputs.preset.schema import _fmt



class _Refused(Exception):
    def __init__(self, message: str):
        self.message = message


class _PresetLoader(yaml.SafeLoader):
    """SafeLoader that refuses alias bombs, deep nesting, duplicate and non-text keys."""

    def __init__(self, stream):
        super().__init__(stream)
        self._aliases = 0
        self._nodes = 0
        self._depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > config.MAX_PRESET_ALIASES:
                mark = self.peek_event().start_mark
                raise _Refused(
                    f"line {mark.line + 1}: expected at most {config.MAX_PRESET_ALIASES} YAML aliases "
                    "(alias bombs are refused), got more"
                )
            return super().compose_node(parent, index)
        self._nodes += 1
        self._depth += 1
        if self._nodes > config.MAX_PRESET_NODES:
            raise _Refused(f"expected at most {config.MAX_PRESET_NODES} YAML values, got more")
        if self._depth > config.MAX_PRESET_DEPTH:
            mark = self.peek_event().start_mark
            raise _Refused(f"line {mark.line + 1}: expected nesting at most {config.MAX_PRESET_DEPTH} deep, got deeper")
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            own = [k for k, _ in node.value if k.tag != "tag:yaml.org,2002:merge"]
            self.flatten_mapping(node)  # merged (<<) pairs come first and may be overridden
            seen = set()
            for key_node, _ in node.value[len(node.value) - len(own):]:
                key = self.construct_object(key_node, deep=deep)
                if not isinstance(key, str):
                    raise yaml.constructor.ConstructorError(
                        None, None, f"expected a text key, got {_fmt(key)}", key_node.start_mark
                    )
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key '{key}'", key_node.start_mark
                    )
                seen.add(key)
        return yaml.constructor.BaseConstructor.construct_mapping(self, node, deep=deep)


# PyYAML (YAML 1.1) reads 1e-3 as a string; a preset means a number.
_PresetLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _check_expansion(root) -> None:
    """Refuse a node graph that expands (aliases followed) past the node or depth limit, or loops."""
    weight: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()

    def children(node):
        if isinstance(node, yaml.MappingNode):
            return [n for pair in node.value for n in pair]
        if isinstance(node, yaml.SequenceNode):
            return node.value
        return []

    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        nid = id(node)
        if done:
            on_path.discard(nid)
            kids = children(node)
            weight[nid] = 1 + sum(weight[id(k)] for k in kids)
            depth[nid] = 1 + max((depth[id(k)] for k in kids), default=0)
            if weight[nid] > config.MAX_PRESET_NODES:
                raise _Refused(f"expected at most {config.MAX_PRESET_NODES} YAML values after aliases, got more")
            if depth[nid] > config.MAX_PRESET_DEPTH:
                raise _Refused(f"expected nesting at most {config.MAX_PRESET_DEPTH} deep after aliases, got deeper")
            continue
        if nid in weight:
            continue
        on_path.add(nid)
        stack.append((node, True))
        for kid in children(node):
            if id(kid) in on_path:
                raise _Refused(f"line {kid.start_mark.line + 1}: expected no recursive YAML alias, got one")
            if id(kid) not in weight:
                stack.append((kid, False))


def _parse_yaml(text: str, where: str) -> Any:
    loader = None
    try:
        loader = _PresetLoader(text)  # the reader already refuses control characters
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expansion(node)
        return loader.construct_document(node)
    except _Refused as e:
        raise InputError(where, e.message) from None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        what = e.problem or e.context or "malformed YAML"
        syntax = isinstance(e, (yaml.scanner.ScannerError, yaml.parser.ParserError))
        kind = "YAML syntax error" if syntax else "YAML error"
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise InputError(where, " ".join(f"{kind}{at}: {what}".split())) from None
    except yaml.YAMLError as e:
        raise InputError(where, " ".join(f"YAML error: {e}".split())) from None
    except RecursionError:
        raise InputError(where, f"expected nesting at most {config.MAX_PRESET_DEPTH} deep, got deeper") from None
    finally:
        if loader is not None:
            loader.dispose()


def _tree_copy(v: Any) -> Any:
    """Copy dicts and lists without sharing (YAML aliases share; an override must not edit both)."""
    if isinstance(v, dict):
        return {k: _tree_copy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_tree_copy(x) for x in v]
    return v
