"""The mass table (``data/masses.toml``): mass, CoM and inertia of every moving link.

Entries for the right side default to the left side's, mirrored in the torso's xz plane.
A user file replaces the entries it lists (``robonova urdf --masses mine.toml``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import datafile
from ..errors import ConfigError
from . import kk

DEFAULT_PATH = datafile.data_path("masses.toml")
_MIRROR = np.diag([1.0, -1.0, 1.0])


@dataclass(frozen=True)
class LinkMass:
    link: str
    mass: float  # kg
    com: tuple[float, ...]  # m, link frame (x, y, z)
    box: tuple[float, ...]  # m, link frame axes (x, y, z)
    source: str

    def inertia(self) -> np.ndarray:
        """Inertia about the CoM (kg·m²) of a solid box of the link's mass."""
        a, b, c = self.box
        return self.mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def moving_links() -> list[str]:
    return ["torso"] + [r.frame for r in kk.rows() if r.joint]


def _rotation_at_zero(link: str) -> np.ndarray:
    return np.eye(3) if link == "torso" else kk.fk(link, {})[:3, :3]


def _mirror(entry: LinkMass, link: str) -> LinkMass:
    src = "l_" + link[2:]
    R_l, R_r = _rotation_at_zero(src), _rotation_at_zero(link)
    M = R_r.T @ _MIRROR @ R_l  # left link frame -> right link frame, mirrored
    com = tuple(float(v) for v in M @ np.array(entry.com))
    box = tuple(float(v) for v in np.abs(M) @ np.array(entry.box))
    return LinkMass(link, entry.mass, com, box, entry.source + " (mirrored from " + src + ")")


def _parse(path) -> dict[str, LinkMass]:
    raw = datafile.load(path)
    links = set(moving_links())
    datafile.check_keys(path, raw, links)
    out = {}
    for name, e in raw.items():
        if not isinstance(e, dict):
            raise ConfigError(f"{path}: [{name}] must be a table with mass, com, box, source")
        datafile.check_keys(path, e, {"mass", "com", "box", "source"}, name)
        m = datafile.number(path, e, "mass", name)
        if not m > 0:
            raise ConfigError(f"{path}: {name}.mass must be > 0 kg, not {m}")
        box = datafile.vector(path, e, "box", 3, name)
        if min(box) < 0:
            raise ConfigError(f"{path}: {name}.box sizes must be >= 0 m")
        out[name] = LinkMass(name, m, datafile.vector(path, e, "com", 3, name), box, str(e.get("source", path)))
    return out


def load(path=None) -> dict[str, LinkMass]:
    """{link: LinkMass} for every moving link: the shipped table, updated by ``path``."""
    return dict(_load(None if path is None else str(path)))


@lru_cache(maxsize=8)
def _load(path):
    table = _parse(DEFAULT_PATH)
    if path is not None:
        table.update(_parse(path))
    out = {}
    for link in moving_links():
        if link in table:
            out[link] = table[link]
        elif link.startswith("r_") and "l_" + link[2:] in table:
            out[link] = _mirror(table["l_" + link[2:]], link)
        else:
            raise ConfigError(f"{DEFAULT_PATH}: no mass entry for link {link!r}")
    return tuple(out.items())


def total_mass(table: dict[str, LinkMass]) -> float:
    return sum(e.mass for e in table.values())
