"""Reading the project's TOML data files with errors that name the file and the key."""

from __future__ import annotations

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib
import math
from pathlib import Path

from .errors import ConfigError
from .files import read_text


def data_path(*parts: str) -> Path:
    """A file shipped in ``robonova/data``."""
    return Path(__file__).resolve().parent.joinpath("data", *parts)


def load(path) -> dict:
    """A TOML data file as a dict (at most 1 MiB of UTF-8 text); ``ConfigError`` names the
    file and what is wrong with it."""

    path = Path(path)
    text = read_text(path, limit=2**20, error=lambda p, reason: ConfigError(f"{p}: {reason}"))
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML ({e})") from e
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML (nested too deeply)") from None
    except ValueError as e:  # an integer of more than Python's 4300 digits
        raise ConfigError(f"{path}: not a data file robonova reads ({str(e).split(';')[0]})") from None
    try:
        _check_integers(path, raw, "")
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML (nested too deeply)") from None
    return raw


#: the largest integer a data file may hold (a seed, an id, a count: none comes near)
MAX_INT = 2**63


def _check_integers(path, value, where: str) -> None:
    """A ``ConfigError`` naming the key of an integer beyond ``MAX_INT`` (a float cannot hold it,
    a check of it would raise OverflowError)."""
    if isinstance(value, dict):
        for k, v in value.items():
            _check_integers(path, v, f"{where}.{k}" if where else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_integers(path, v, f"{where}[{i}]")
    elif isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_INT:
        digits = len(str(abs(value))) if abs(value) < 10**4000 else "thousands of"
        raise ConfigError(f"{path}: {where} is an integer of {digits} digits: not a number robonova reads")


def table(path, raw: dict, key: str, where: str = "") -> dict:
    """``raw[key]`` if it is a TOML table (missing: an empty one), else a ``ConfigError``."""
    value = raw.get(key, {})
    if not isinstance(value, dict):
        raise ConfigError(f"{path}: {where + '.' if where else ''}{key} must be a table ([{key}]), not {value!r}")
    return value


def check_keys(path, table: dict, allowed, where: str = "") -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ConfigError(
            f"{path}: unknown key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}"
            f"{' in ' + where if where else ''}; allowed: {', '.join(sorted(allowed))}"
        )


def number(path, table: dict, key: str, where: str = "") -> float:
    try:
        value = table[key]
    except KeyError as e:
        raise ConfigError(f"{path}: missing key {key!r}{' in ' + where if where else ''}") from e
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{path}: {where + '.' if where else ''}{key} must be a finite number, not {value!r}")
    return float(value)


def vector(path, table: dict, key: str, n: int, where: str = "") -> tuple[float, ...]:
    value = table.get(key)
    if (not isinstance(value, list) or len(value) != n
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise ConfigError(f"{path}: {where + '.' if where else ''}{key} must be a list of {n} numbers, not {value!r}")
    return tuple(float(v) for v in value)
