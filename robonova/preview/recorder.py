"""A meshcat "window" that records the scene instead of sending it to a server, and writes it
as one self-contained HTML page (meshcat's own viewer script inlined: no network, no server)."""

from __future__ import annotations

import base64
from dataclasses import dataclass, field
from pathlib import Path

from .. import optional


def meshcat_modules():
    return (optional.load("meshcat"), optional.load("meshcat.geometry"), optional.load("meshcat.transformations"),
            optional.load("umsgpack"))


@dataclass
class _Node:
    object: bytes | None = None
    transform: bytes | None = None
    # name -> command: the last value set (what meshcat's server leaves, replaying them all in order)
    properties: dict = field(default_factory=dict)
    animation: bytes | None = None
    children: dict = field(default_factory=dict)


class SceneRecorder:
    """A meshcat "window" that records the scene instead of sending it to a server.

    It keeps the same scene tree as meshcat's server (objects, transforms, properties,
    animation per path) and writes it as a self-contained HTML page.
    """

    def __init__(self):
        self.tree = _Node()
        self.web_url = None

    def _find(self, path: str) -> _Node:
        node = self.tree
        for part in [p for p in path.split("/") if p]:
            node = node.children.setdefault(part, _Node())
        return node

    def send(self, command) -> None:
        _, _, _, umsgpack = meshcat_modules()
        data = command.lower()
        packed = umsgpack.packb(data)
        kind, path = data["type"], data["path"]
        if kind == "delete":
            parts = [p for p in path.split("/") if p]
            if parts:
                self._find("/".join(parts[:-1])).children.pop(parts[-1], None)
            else:
                self.tree = _Node()
            return
        node = self._find(path)
        if kind == "set_object":
            node.object, node.properties = packed, {}
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties[data["property"]] = packed
        elif kind == "set_animation":
            node.animation = packed

    def _walk(self, node=None):
        node = node or self.tree
        yield node
        for child in node.children.values():
            yield from self._walk(child)

    def commands(self) -> list[bytes]:
        out = []
        for n in self._walk():
            out += ([n.object] if n.object else []) + list(n.properties.values()) + ([n.transform] if n.transform else [])
            if n.animation:
                out.append(n.animation)
        return out

    def html(self, title: str = "robonova preview", controls: str = "", script: str = "") -> str:
        """The page; ``controls`` (HTML) over the viewer, ``script`` (JS, with ``viewer``) run
        once the scene is loaded."""
        meshcat, _, _, _ = meshcat_modules()
        js = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
        cmds = "\n".join(
            f'await viewer.handle_command_bytearray(Uint8Array.from(atob("{base64.b64encode(c).decode()}"), '
            "ch => ch.charCodeAt(0)));" for c in self.commands())
        return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
{controls}
<script>{js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(async () => {{
{cmds}
{script}
document.title = {title!r} + " (ready)";
}})();
</script>
</body>
</html>
"""
