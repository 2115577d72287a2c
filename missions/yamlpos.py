"""Line numbers of YAML items, so that every problem can say where it is."""

from __future__ import annotations

from collections.abc import Iterable

import yaml


class LineIndex:
    """Look up the 1-based line of an item given its path (``('waypoints', 2, 'type')``)."""

    def __init__(self, root: yaml.Node | None):
        self._root = root

    def line_of(self, loc: Iterable[str | int], key: bool = False) -> int | None:
        """Line of the value at ``loc``; with ``key`` the line of its key.

        Falls back to the deepest enclosing item that exists (a missing field is
        reported on the line of the mapping that lacks it).
        """
        node = self._root
        best = node.start_mark.line + 1 if node is not None else None
        parts = list(loc)
        for i, part in enumerate(parts):
            nxt = None
            if isinstance(node, yaml.MappingNode):
                for k, v in node.value:
                    if isinstance(k, yaml.ScalarNode) and k.value == str(part):
                        if key and i == len(parts) - 1:
                            return k.start_mark.line + 1
                        nxt = v
                        break
            elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
                if 0 <= part < len(node.value):
                    nxt = node.value[part]
            if nxt is None:
                return best
            node = nxt
            best = node.start_mark.line + 1
        return best
