"""A named step of the controller tick: one CasADi function over its own memory and parameters.

A :class:`Stage` is a free function over named blocks (as Pinocchio's algorithms are free
functions over a model/data pair):

    ``body(mem, inputs, params) -> (mem_next, out)``

- ``mem`` (fields :attr:`Stage.reads`): the last tick's values of the memory fields it reads,
- ``inputs`` (fields :attr:`Stage.inputs`): outputs of earlier stages, named ``stage.field``
  (``tick.sensors`` and ``tick.command`` are the tick's own inputs),
- ``params`` (fields :attr:`Stage.params`): its block of the parameter vector,
- ``mem_next`` (layout :attr:`Stage.memory`): the new values of the memory fields it owns,
- ``out`` (layout :attr:`Stage.outputs`): what later stages (and the tick's outputs) read.

As a CasADi function (:meth:`Stage.function`) it takes the tick's whole memory and parameter
vectors and the whole output vectors of the stages it reads, and picks its fields itself: the
tick calls it on pointers to its buffers, without copying.

Every field is a field of the tick's flat layouts (same name, size, unit), so a pipeline of
stages is wired by name (``control/sense.py``), and the table of the docs is generated from the
stages (:func:`stage_rows`). The function is an SX graph; the tick's wiring calls it from an MX graph,
which the controller expands into one SX graph (``control/sense.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

import casadi as ca

from scalf_casadi.layout import Field, Layout

EMPTY = Layout("empty", [])
"""A layout without fields (a stage that reads no memory, owns none or has no parameters)."""

StageBody = Callable[[dict, dict, dict], tuple[dict, dict]]
"""``body(mem, inputs, params) -> (mem_next, out)``: dicts of CasADi SX expressions by field
name (``inputs`` by ``stage.field``)."""


def pick(layout: Layout, name: str, names: Iterable[str]) -> Layout:
    """The layout ``name`` of the fields ``names`` of ``layout`` (in the order given)."""
    by_name = {f.name: f for f in layout.fields}
    return Layout(name, [by_name[n] for n in names])


def signals(name: str, sources: Iterable[tuple[str, Layout, Iterable[str]]]) -> Layout:
    """Input layout of a stage: for each (stage name, its outputs, field names) the fields
    ``stage.field`` with the outputs' sizes, units and docs."""
    out = []
    for stage, layout, names in sources:
        by_name = {f.name: f for f in layout.fields}
        out += [Field(f"{stage}.{n}", by_name[n].size, by_name[n].unit, by_name[n].doc)
                for n in names]
    return Layout(name, out)


@dataclass(frozen=True)
class Stage:
    """One step of the tick (module doc).

    Attributes:
        name: short name (``gait``); the CasADi function is :attr:`function_name`.
        doc: one line: what it computes.
        equations: the paper's equations it implements ("" if none), e.g. "eq. 10-11".
        body: the computation (:data:`StageBody`).
        outputs: what it hands to later stages.
        inputs: outputs of earlier stages it reads (``stage.field``).
        reads: memory fields it reads (the last tick's values).
        memory: memory fields it owns (writes); a field has one owner.
        params: its block of the parameter vector.
    """

    name: str
    doc: str
    equations: str
    body: StageBody = field(repr=False, compare=False)
    outputs: Layout = EMPTY
    inputs: Layout = EMPTY
    reads: Layout = EMPTY
    memory: Layout = EMPTY
    params: Layout = EMPTY

    @property
    def function_name(self) -> str:
        return f"sense_{self.name}"

    @property
    def sources(self) -> tuple[str, ...]:
        """The stages whose outputs it reads, in the order of :attr:`inputs`."""
        return tuple(dict.fromkeys(n.split(".", 1)[0] for n in self.inputs.names))

    def function(self, memory: Layout, params: Layout, sources: Mapping[str, Layout]
                 ) -> ca.Function:
        """The stage as a named SX function over whole vectors, so that the tick hands it
        pointers (no copies): ``(mem, params, <source>...) -> (mem_next, out)``, ``mem`` of
        layout ``memory`` (the tick's memory), ``params`` of ``params`` (the tick's
        parameters) and one output vector of each stage of :attr:`sources` (layouts
        ``sources``). The body sees only the fields the stage declares."""
        mem, par = ca.SX.sym("mem", memory.size), ca.SX.sym("params", params.size)
        src = {name: ca.SX.sym(name, sources[name].size) for name in self.sources}

        def fields(layout: Layout, flat: Layout, vec: ca.SX, prefix: str = "") -> dict:
            out = {}
            for f in layout.fields:
                name = f.name[len(prefix):]
                part = vec[flat.slice(name)]
                if part.numel() != f.size:
                    raise ValueError(f"{self.name}: {f.name} has {part.numel()} values in "
                                     f"{flat.name}, {f.size} declared")
                out[f.name] = part
            return out

        s_in = {}
        for name in self.sources:
            block = Layout(name, [f for f in self.inputs.fields if f.name.startswith(name + ".")])
            s_in.update(fields(block, sources[name], src[name], name + "."))
        mem_next, out = self.body(fields(self.reads, memory, mem), s_in,
                                  fields(self.params, params, par))
        # cse: identical subexpressions (leg Jacobians, J^-T of eq. 20) are computed once.
        return ca.Function(self.function_name, [mem, par, *src.values()],
                           [_pack(self.memory, mem_next), _pack(self.outputs, out)],
                           ["mem", "params", *src], ["mem_next", "out"], {"cse": True})


def _pack(layout: Layout, values: dict) -> ca.SX:
    return layout.pack_sx(values) if layout.fields else ca.SX(0, 1)


def stage_rows(stages: Iterable[Stage]) -> list[tuple[str, str, str, str, str, str]]:
    """(stage, what, inputs, outputs, memory, equations) of each stage, as Markdown cells."""
    def names(layout: Layout) -> str:
        return ", ".join(f"`{f.name}`" for f in layout.fields) or "-"
    return [(f"`{s.function_name}`", s.doc, names(s.inputs), names(s.outputs), names(s.memory),
             s.equations or "-") for s in stages]
