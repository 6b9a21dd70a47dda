"""Loading scenarios (TOML, ``--set`` overrides, presets) and writing configs back."""

from __future__ import annotations

import dataclasses
import tomllib
import typing
from pathlib import Path
from typing import Any

import tomli_w

from scalf_casadi.config.base import ConfigError
from scalf_casadi.config.paths import SCENARIO_DIR
from scalf_casadi.config.presets import apply_presets
from scalf_casadi.config.scenario import ScenarioConfig
from scalf_casadi.config.validation import _build, _check_defaults


def _set_dotted(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for p in parts[:-1]:
        child = node.setdefault(p, {})
        if not isinstance(child, dict):
            raise ConfigError(f"{key}: {p} is a value, not a table (KEY names a value inside "
                              "tables, e.g. controller.mpc.horizon)")
        node = child
    node[parts[-1]] = value


def parse_override(text: str) -> tuple[str, Any]:
    """Parse one ``KEY=VALUE`` override (VALUE in TOML syntax; bare words become strings)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected KEY=VALUE, e.g. duration=5 or "
                          "command.velocity=[0.5,0,0]")
    key, raw = (s.strip() for s in text.split("=", 1))
    if not key or not all(p.isidentifier() for p in key.split(".")):
        raise ConfigError(f"--set {text!r}: {key!r} is not a dotted key such as "
                          "controller.mpc.horizon")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        if raw and all(c.isalnum() or c in "-_./" for c in raw) and raw.lower() not in ("nan", "inf"):
            value = raw
        else:
            raise ConfigError(f"--set {key}: {raw!r} is not a TOML value (numbers, true/false, "
                              "[a, b, c] or a quoted string)") from None
    return key, value


def scenario_names() -> list[str]:
    """Names of the shipped scenarios (``scenarios/*.toml``)."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def resolve_scenario_path(name_or_path: str) -> Path:
    """Path of a shipped scenario name or of a TOML file."""
    p = Path(name_or_path)
    if p.is_dir() and not (SCENARIO_DIR / f"{name_or_path}.toml").is_file():
        raise ConfigError(f"scenario {name_or_path!r} is a folder; give a TOML file or a shipped "
                          f"scenario name (one of: {', '.join(scenario_names())})")
    if p.suffix == ".toml" or p.is_file():
        if not p.is_file():
            raise ConfigError(f"scenario file {name_or_path!r} does not exist")
        return p
    shipped = SCENARIO_DIR / f"{name_or_path}.toml"
    if shipped.is_file():
        return shipped
    raise ConfigError(f"scenario {name_or_path!r}: no such shipped scenario (one of: "
                      f"{', '.join(scenario_names())}) nor a TOML file")


def config_from_dict(data: dict) -> ScenarioConfig:
    """Checked :class:`ScenarioConfig` from a nested dict (``plant.realism`` preset applied)."""
    cfg = _build(ScenarioConfig, apply_presets(data))
    _check_defaults(cfg)
    return cfg


def load_scenario(name_or_path: str, overrides: list[str] | tuple[str, ...] = ()) -> ScenarioConfig:
    """Load a shipped scenario or a TOML file and apply ``KEY=VALUE`` overrides.

    Raises:
        ConfigError: naming the key and what is allowed.
    """
    path = resolve_scenario_path(name_or_path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: malformed TOML ({e})") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise ConfigError(f"{path}: cannot be read ({e.strerror})") from None
    data.setdefault("name", path.stem)
    for text in overrides:
        key, value = parse_override(text)
        _set_dotted(data, key, value)
    return config_from_dict(data)


def to_dict(cfg: Any) -> dict:
    """Nested plain dict of a config (tuples as lists), for TOML and JSON."""
    out = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if dataclasses.is_dataclass(v):
            out[f.name] = to_dict(v)
        elif isinstance(v, tuple):  # vectors, lists of vectors, lists of tables
            out[f.name] = [to_dict(x) if dataclasses.is_dataclass(x) else
                           list(x) if isinstance(x, tuple) else x for x in v]
        else:
            out[f.name] = v
    return out


def to_toml(cfg: Any) -> str:
    """The resolved config as TOML text (every key, defaults included)."""
    return tomli_w.dumps(to_dict(cfg))


def describe(cls: type = ScenarioConfig, prefix: str = "") -> list[tuple[str, Any, str]]:
    """Every key with its default and documentation, for the user guide."""
    rows = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            rows += describe(hints[f.name], f"{prefix}{f.name}.")
        else:
            rows.append((prefix + f.name, f.default, f.metadata.get("doc", "")))
            element = list_element_section(hints[f.name])
            if element is not None:
                rows += describe(element, f"{prefix}{f.name}[].")
    return rows


def list_element_section(tp: Any) -> type | None:
    """The section type of a list-of-tables field (``tuple[Section, ...]``), else None."""
    args = typing.get_args(tp) if typing.get_origin(tp) is tuple else ()
    if len(args) == 2 and args[1] is Ellipsis and dataclasses.is_dataclass(args[0]):
        return args[0]
    return None
