"""The one YAML reader of dzvload's input files (studies, sweep sections, aircraft descriptions).

* Safe: PyYAML's safe loader (libyaml's parser when PyYAML is built with it); no Python
  object tags.
* Strict: a key given twice in one mapping is an error with its line, not a silent
  overwrite; ``1e-3`` is a float, as in YAML 1.2 (PyYAML's YAML 1.1 reads it as a string);
  ``-0.0`` is read as ``0.0`` (the sign of zero means nothing in any dzvload field, so every
  field treats it the same).
* Bounded: the document is composed into its node graph first and its size counted with
  every alias expanded, before any Python object is built. A file whose expansion exceeds
  :data:`MAX_NODES` values (an "alias bomb": a few hundred bytes that expand to billions of
  values) is refused at once, in a fraction of a second and of a megabyte.

Every problem is a one-line :class:`dzvload.errors.InputError` naming the file and line.
"""

from __future__ import annotations

import re
from typing import Any

from dzvload.errors import InputError, shown

#: Largest number of YAML values (scalars, sequences and mappings) a document may hold
#: with its aliases expanded. A study has a few hundred; a sweep a few thousand.
MAX_NODES = 200_000

_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")


def _loader(source: str):
    import yaml

    class Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # libyaml's parser when built with it
        """SafeLoader that rejects duplicate keys and reads 1e-3 as a float (YAML 1.2)."""

    def construct_mapping(loader, node, deep=False):
        loader.flatten_mapping(node)
        out = {}
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node, deep=deep)
            try:
                seen = key in out
            except TypeError:  # an unhashable key (a mapping or list as key)
                mark = key_node.start_mark
                raise InputError(source, None, "", message=f"{source} line {mark.line + 1}: a mapping or list used "
                                 "as a key - keys that are names or numbers") from None
            if seen:
                mark = key_node.start_mark
                raise InputError(
                    "study", key, "",
                    message=f"{source} line {mark.line + 1}: {shown(key)} - each key once per mapping (duplicate key)",
                )
            out[key] = loader.construct_object(value_node, deep=deep)
        return out

    def construct_float(loader, node):
        value = loader.construct_yaml_float(node)
        return 0.0 if value == 0 else value  # -0.0: the sign of zero means nothing in any input

    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, construct_mapping)
    Loader.add_constructor("tag:yaml.org,2002:float", construct_float)
    Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789"))
    return Loader


def expanded_size(node, limit: int = MAX_NODES) -> int:
    """Number of values of a composed YAML node graph with every alias expanded.

    Counted on the graph (each distinct node once, with the size of its subtree
    memoised), so the count of a billion-value alias bomb costs a few hundred steps. Stops
    counting above *limit*.
    """
    import yaml

    sizes: dict[int, int] = {}
    stack = [(node, False)]
    while stack:  # post-order without recursion (deep documents)
        n, done = stack.pop()
        if id(n) in sizes:
            continue
        kids = []
        if isinstance(n, yaml.SequenceNode):
            kids = list(n.value)
        elif isinstance(n, yaml.MappingNode):
            kids = [x for pair in n.value for x in pair]
        if done or not kids:
            total = 1 + sum(sizes.get(id(k), 0) for k in kids)
            sizes[id(n)] = min(total, limit + 1)
            continue
        stack.append((n, True))
        stack.extend((k, False) for k in kids if id(k) not in sizes)
    return sizes[id(node)]


def parse_yaml(text: str, source: str = "study", max_nodes: int = MAX_NODES) -> Any:
    """Parse YAML text (module docstring); errors become one-line :class:`InputError` with the line."""
    import yaml

    loader = _loader(source)(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        size = expanded_size(node, max_nodes)
        if size > max_nodes:
            raise InputError(source, None, "", message=f"{source}: more than {max_nodes} values with its aliases "
                             "expanded - a smaller document (aliases that repeat a node many times are refused)")
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{source} line {mark.line + 1}, column {mark.column + 1}" if mark is not None else source
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(where, None, "", message=f"{where}: YAML syntax error - {problem}") from None
    except RecursionError:
        raise InputError(source, None, "", message=f"{source}: nested too deeply - a flatter document") from None
    finally:
        loader.dispose()
