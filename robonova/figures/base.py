"""What every figure shares: matplotlib without a display, the output formats, atomic saves."""

from __future__ import annotations

from pathlib import Path

from .. import optional
from ..errors import InvalidInput
from ..files import atomic_open

FORMATS = (".png", ".svg", ".pdf")


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    matplotlib = optional.load("matplotlib")

    matplotlib.use("Agg")
    plt = optional.load("matplotlib.pyplot")

    return plt


def check_output(path) -> Path:
    """``path`` if its extension names a figure format, else an ``InvalidInput``."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise InvalidInput(f"{path}: the figure format comes from the extension: {', '.join(FORMATS)}")
    return path


def save(fig, path) -> Path:
    """Write ``fig`` to ``path`` atomically, in the format its extension names."""
    path = check_output(path)
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format=path.suffix[1:].lower(), dpi=110)
    return path
