"""One-line descriptions of a config's fields, from its declaration (docs/design.md §2).

A field's description (shown by ``goalbayes config`` and written above it in a TOML file by
:func:`goalbayes.workflow.config.toml_from_config`) is its
``dataclasses.field(metadata={"doc": ...})`` or, failing that, its entry in the Google-style
``Attributes:`` (or ``Args:``) docstring section of its class or the nearest base that
documents it.
"""

from __future__ import annotations

import dataclasses
import re

__all__ = ["field_docs"]

_SECTION = re.compile(r"^\s*(Attributes|Args|Fields):\s*$")
_ROLE = re.compile(r":\w+:`(~?)([^`]+)`")  # Sphinx roles, shown as plain names


def _plain_role(match: re.Match) -> str:
    name = match.group(2)
    return name.rsplit(".", 1)[-1] if match.group(1) else name


_ENTRY = re.compile(r"^(\s*)(\w+)(?:\s*\([^)]*\))?:\s*(.*)$")


def _docstring_entries(doc: str) -> dict[str, str]:
    out: dict[str, str] = {}
    lines = doc.expandtabs().splitlines()
    i = 0
    while i < len(lines):
        if not _SECTION.match(lines[i]):
            i += 1
            continue
        i += 1
        indent = None
        current = None
        while i < len(lines):
            line = lines[i]
            if not line.strip():
                i += 1
                if i < len(lines) and _SECTION.match(lines[i]):
                    break
                continue
            depth = len(line) - len(line.lstrip())
            m = _ENTRY.match(line)
            if indent is None and m:
                indent = depth
            if indent is None or depth < indent:
                break
            if m and depth == indent:
                current = m.group(2)
                out[current] = m.group(3).strip()
            elif current is not None:
                out[current] = (out[current] + " " + line.strip()).strip()
            i += 1
    return out


def field_docs(cls: type) -> dict[str, str]:
    """One-line description of each field of a config class (empty string if undocumented).

    From the field's ``metadata["doc"]``, else the ``Attributes:`` (or ``Args:``) section of
    the docstring of the class or of the nearest base that documents it; reStructuredText
    markup (double backquotes, ``:mod:`x``` roles) is shown as plain text.
    """
    from_doc: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        from_doc.update(_docstring_entries(klass.__dict__.get("__doc__") or ""))
    docs = {}
    for f in dataclasses.fields(cls):
        text = str(f.metadata.get("doc") or from_doc.get(f.name, ""))
        text = _ROLE.sub(_plain_role, text)
        docs[f.name] = " ".join(text.replace("``", "").split())
    return docs
