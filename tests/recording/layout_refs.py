"""The channel references of a Foxglove layout (the JSON the recording view ships)."""

from __future__ import annotations

from collections.abc import Collection


def layout_references(layout: object, keys: Collection[str]) -> list[str]:
    """Every string value under one of ``keys`` anywhere in ``layout`` (nested dicts and
    lists), in document order: the ``/topic.field[i]`` paths its panels plot."""
    refs: list[str] = []

    def walk(node: object) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                if key in keys and isinstance(value, str):
                    refs.append(value)
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(layout)
    return refs
