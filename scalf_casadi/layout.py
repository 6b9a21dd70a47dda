"""Named layouts of flat vectors, defined once and used by the model, the controller, logs and FMUs.

A :class:`Layout` maps names to contiguous slices of a flat float vector, so CasADi functions can
take and return plain vectors (which generated C and FMUs can carry) while Python code reads
fields by name. Example::

    TRUNK = Layout("trunk_state", [("theta", 3), ("p", 3), ("omega", 3), ("v", 3), ("g", 3)])
    TRUNK.slice("p")       # slice(3, 6)
    TRUNK.size             # 15
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Field:
    """One named block of a layout.

    Attributes:
        name: block name (a valid identifier).
        size: number of scalars.
        unit: physical unit of each scalar (documentation and FMU variable table).
        doc: one-line description including the frame.
    """

    name: str
    size: int
    unit: str = ""
    doc: str = ""


@dataclass(frozen=True)
class Layout:
    """An ordered set of named blocks of a flat vector."""

    name: str
    fields: tuple[Field, ...]
    _offsets: dict = field(init=False, repr=False, compare=False)

    def __init__(self, name: str, fields: Iterable[Field | tuple]) -> None:
        object.__setattr__(self, "name", name)
        fs = tuple(f if isinstance(f, Field) else Field(*f) for f in fields)
        names = [f.name for f in fs]
        if len(set(names)) != len(names):
            raise ValueError(f"layout {name}: duplicate field names in {names}")
        object.__setattr__(self, "fields", fs)
        offsets, k = {}, 0
        for f in fs:
            offsets[f.name] = (k, k + f.size)
            k += f.size
        object.__setattr__(self, "_offsets", offsets)

    @property
    def size(self) -> int:
        """Total number of scalars."""
        return sum(f.size for f in self.fields)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    def slice(self, name: str) -> slice:
        """Slice of block ``name`` in the flat vector."""
        a, b = self._offsets[name]
        return slice(a, b)

    def index(self, name: str) -> int:
        """Index of a block of size one."""
        a, b = self._offsets[name]
        if b - a != 1:
            raise ValueError(f"{self.name}.{name} has size {b - a}, not 1")
        return a

    def get(self, vec, name: str):
        """Block ``name`` of ``vec`` (numpy array or CasADi expression)."""
        return vec[self.slice(name)]

    def unpack(self, vec) -> dict:
        """All blocks of ``vec`` as a dict name -> sub-vector."""
        return {f.name: vec[self.slice(f.name)] for f in self.fields}

    def pack(self, values: Mapping[str, object], default: float | None = None) -> np.ndarray:
        """Flat numpy vector from a mapping name -> values (missing blocks take ``default``)."""
        out = np.zeros(self.size)
        for f in self.fields:
            if f.name in values:
                out[self.slice(f.name)] = np.ravel(np.asarray(values[f.name], dtype=float))
            elif default is None:
                raise KeyError(f"{self.name}: missing block {f.name!r}")
            else:
                out[self.slice(f.name)] = default
        return out

    def pack_sx(self, values: Mapping[str, object]):
        """Flat CasADi column from expressions by name, in layout order (all blocks required)."""
        import casadi as ca

        missing = [f.name for f in self.fields if f.name not in values]
        extra = sorted(set(values) - set(self.names))
        if missing or extra:
            raise KeyError(f"{self.name}: missing {missing}, unknown {extra}")
        parts = []
        for f in self.fields:
            v = ca.SX(values[f.name]) if not isinstance(values[f.name], ca.SX) else values[f.name]
            v = ca.vec(v)
            if v.numel() != f.size:
                raise ValueError(f"{self.name}.{f.name}: {v.numel()} values, expected {f.size}")
            parts.append(v)
        return ca.densify(ca.vertcat(*parts))

    def scalar_names(self) -> list[str]:
        """One name per scalar: ``block`` for size 1, ``block[i]`` otherwise."""
        out = []
        for f in self.fields:
            out += [f.name] if f.size == 1 else [f"{f.name}[{i}]" for i in range(f.size)]
        return out
