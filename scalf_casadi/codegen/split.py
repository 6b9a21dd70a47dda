"""One big SX Function -> the same operations in several C functions (an opt-in build-time
lever: ``codegen.build.generate_c(..., split_above=N)``).

CasADi writes an SX Function as one straight-line C function, and gcc's register allocation and
data-flow passes are superlinear in its length. :func:`split_sx_function` cuts the function's
operation list (its algorithm, in CasADi's order) into consecutive parts, each an SX Function of
its own, called in order from a thin MX Function with the original name, inputs and outputs:

* part ``c`` takes the original inputs and the vectors ``v_d`` (d < c) of the values earlier
  parts computed that it uses, and returns ``v_c``, the values it computed that a later part
  uses (the last part returns the original outputs); constants and input entries are re-read
  where they are used, and the cuts fall where the fewest values cross;
* every operation is re-created from the same operands in the same order (a value of an earlier
  part becomes an input symbol of the later one), so the result equals the original bit for bit
  (``tests/codegen/test_split.py``).

Measured on ``controller_sense`` (12,000 operations; gcc 12 -O2, two shared cores): on a loaded
machine it compiled in 39 s whole and 16 s in three parts; on a lightly loaded one the
controller's file built in 13.8 s whole and 20.4 s split (``scripts/build_time_compare.py``, the
MPC's file beside it with -j2). The split costs run time: the values handed on and the MX
wrapper's output copies made the tick's median 17 % slower (2.4 us). Hence off by default.
"""

from __future__ import annotations

import casadi as ca

SPLIT_ABOVE_INSTRUCTIONS = 8000
"""Shortest SX Function :func:`split_sx_function` splits by default, operations."""
MAX_C_FUNCTION_INSTRUCTIONS = 6000
"""Largest part of a split Function, operations (the parts have between half of it and it;
``controller_sense`` in parts of 1,000-6,000 compiled in 15-17 s on the loaded machine)."""

_NOT_SPLIT = (ca.OP_CALL, ca.OP_PARAMETER)
"""Operations the splitter does not re-create (a Function holding one is left whole)."""


def split_sx_function(f: ca.Function, max_instructions: int = MAX_C_FUNCTION_INSTRUCTIONS,
                      above: int = SPLIT_ABOVE_INSTRUCTIONS) -> ca.Function:
    """``f`` as an MX Function calling SX parts of at most about ``max_instructions`` operations.

    Args:
        f: any CasADi Function; only an SX Function of more than ``above`` and more than
            ``max_instructions`` operations (and free of calls and free parameters) is split,
            anything else is returned as it is.
        max_instructions: operations of one part (>= 1): each part has between half of it and
            it, plus the constants and input entries it re-reads (cut where the fewest values
            cross).
        above: operations of the shortest Function that is split.

    Returns:
        A Function with ``f``'s name, input and output names and sparsity, whose parts are
        ``<name>_part0``, ``<name>_part1``, ... (in the generated C: static functions).
    """
    if max_instructions < 1:
        raise ValueError(f"split_sx_function: max_instructions must be >= 1, "
                         f"got {max_instructions}")
    if not f.is_a("SXFunction") or f.n_instructions() <= max(max_instructions, above):
        return f
    n = f.n_instructions()
    ops = [f.instruction_id(k) for k in range(n)]
    ins = [f.instruction_input(k) for k in range(n)]
    if any(op in _NOT_SPLIT for op in ops) or any(len(i) > 2 for i in ins):
        return f
    outs = [f.instruction_output(k) for k in range(n)]

    # Pass 1: number every value (work slots are reused); the instruction that computes it, the
    # values each operation reads, and the last reader of each value (outputs: the end).
    slot: dict[int, int] = {}
    value_at: list[int] = []
    last_read: list[int] = []
    reads: list[list[int]] = [[] for _ in range(n)]
    value_of: list[int] = [-1] * n
    for k in range(n):
        op = ops[k]
        if op == ca.OP_OUTPUT:
            reads[k] = [slot[ins[k][0]]]
        elif op not in (ca.OP_INPUT, ca.OP_CONST):
            reads[k] = [slot[w] for w in ins[k]]
        for v in reads[k]:
            last_read[v] = n if op == ca.OP_OUTPUT else k
        if op != ca.OP_OUTPUT:
            value_of[k] = len(value_at)
            value_at.append(k)
            last_read.append(k)
            slot[outs[k][0]] = value_of[k]
    # Constants and input entries are re-created where they are read: never handed on.
    fresh = [ops[value_at[v]] in (ca.OP_CONST, ca.OP_INPUT) for v in range(len(value_at))]
    cuts = _cuts(n, max_instructions, _live_counts(n, value_at, last_read, fresh))
    part_of = [0] * n
    for part, (a, b) in enumerate(zip([0, *cuts], [*cuts, n])):
        part_of[a:b] = [part] * (b - a)
    n_parts = len(cuts) + 1
    last = n_parts - 1
    value_part = [part_of[k] for k in value_at]
    handed: list[dict[int, int]] = [{} for _ in range(n_parts)]  # value -> position in v_c
    for k in range(n):
        reader = last if ops[k] == ca.OP_OUTPUT else part_of[k]
        for v in reads[k]:
            d = value_part[v]
            if d < reader and not fresh[v] and v not in handed[d]:
                handed[d][v] = len(handed[d])

    # Pass 2: re-create the operations part by part.
    name = f.name()
    in_names = [f.name_in(i) for i in range(f.n_in())]
    out_names = [f.name_out(i) for i in range(f.n_out())]
    mx_in = [ca.MX.sym(in_names[i], f.sparsity_in(i)) for i in range(f.n_in())]
    mx_handed: list[ca.MX] = []
    outputs: list[tuple[int, int, int]] = []  # (output, nonzero, value)
    k = 0
    for part in range(n_parts):
        sx_in = [ca.SX.sym(in_names[i], f.sparsity_in(i)) for i in range(f.n_in())]
        earlier = [ca.SX.sym(f"v{d}", len(handed[d])) for d in range(part)]
        local: dict[int, ca.SX] = {}

        def value(v: int, local=local, earlier=earlier, sx_in=sx_in) -> ca.SX:
            if v in local:
                return local[v]
            if fresh[v]:
                local[v] = _fresh(f, value_at[v], sx_in)
                return local[v]
            d = value_part[v]
            return earlier[d][handed[d][v]]

        while k < n and part_of[k] == part:
            op = ops[k]
            if op == ca.OP_OUTPUT:
                outputs.append((outs[k][0], outs[k][1], reads[k][0]))
            elif op in (ca.OP_INPUT, ca.OP_CONST):
                local[value_of[k]] = _fresh(f, k, sx_in)
            elif len(reads[k]) == 1:
                local[value_of[k]] = ca.SX.unary(op, value(reads[k][0]))
            else:
                local[value_of[k]] = ca.SX.binary(op, value(reads[k][0]), value(reads[k][1]))
            k += 1
        if part < last:
            mine = [None] * len(handed[part])
            for v, pos in handed[part].items():
                mine[pos] = local[v]
            fn = ca.Function(f"{name}_part{part}", [*sx_in, *earlier],
                             [ca.vertcat(*mine) if mine else ca.SX(0, 1)],
                             [*in_names, *[f"v{d}" for d in range(part)]], [f"v{part}"])
            mx_handed.append(fn.call([*mx_in, *mx_handed])[0])
            continue
        nonzeros: list[list[ca.SX]] = [[ca.SX(0)] * f.nnz_out(i) for i in range(f.n_out())]
        for i, j, v in outputs:
            nonzeros[i][j] = value(v)
        res = [ca.SX(f.sparsity_out(i), ca.vertcat(*nonzeros[i])) if nonzeros[i]
               else ca.SX(f.sparsity_out(i)) for i in range(f.n_out())]
        fn = ca.Function(f"{name}_part{part}", [*sx_in, *earlier], res,
                         [*in_names, *[f"v{d}" for d in range(part)]], out_names)
        mx_out = fn.call([*mx_in, *mx_handed])
    return ca.Function(name, mx_in, mx_out, in_names, out_names)


def _fresh(f: ca.Function, k: int, sx_in: list[ca.SX]) -> ca.SX:
    """The value of instruction ``k`` of ``f``, an input entry or a constant, in a part."""
    if f.instruction_id(k) == ca.OP_CONST:
        return ca.SX(f.instruction_constant(k))
    i, nz = f.instruction_input(k)
    return sx_in[i].nz[nz]


def _live_counts(n: int, value_at: list[int], last_read: list[int],
                 fresh: list[bool]) -> list[int]:
    """Values a cut before instruction b would hand on, for b = 0..n-1."""
    diff = [0] * (n + 2)
    for v, (a, b) in enumerate(zip(value_at, last_read)):
        if b > a and not fresh[v]:
            diff[a + 1] += 1
            diff[b + 1] -= 1
    counts, live = [], 0
    for b in range(n):
        live += diff[b]
        counts.append(live)
    return counts


def _cuts(n: int, max_instructions: int, live: list[int]) -> list[int]:
    """Cut positions: each part holds at most ``max_instructions`` operations and at least half
    of that, cut where the fewest values cross (the least handed on)."""
    cuts, start = [], 0
    while n - start > max_instructions:
        lo, hi = start + max(1, max_instructions // 2), start + max_instructions
        best = min(range(lo, hi + 1), key=lambda b: (live[b], -b))
        cuts.append(best)
        start = best
    return cuts
