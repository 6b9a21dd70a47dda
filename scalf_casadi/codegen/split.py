"""One big SX Function -> the same operations in several C functions (shorter compiles).

CasADi writes an SX Function as one straight-line C function; gcc's optimiser is superlinear in
the length of a function (``controller_sense``: 12,000 operations, 290 KB of C in one function,
took most of a minute at -O2). :func:`split_sx_function` cuts the function's operation list
(its algorithm, in CasADi's order) into consecutive parts of at most ``max_instructions``
operations, each an SX Function of its own, called in order from a thin MX Function with the
original name, inputs and outputs:

* part ``c`` takes the original inputs and the vectors ``v_d`` (d < c) of the values earlier
  parts computed that it uses, and returns ``v_c``, the values it computed that a later part
  uses (the last part returns the original outputs);
* every operation is re-created from the same operands in the same order (a value of an earlier
  part becomes an input symbol of the later one), so the result equals the original bit for bit
  (checked by ``tests/codegen/test_split.py``).

Only the C changes: Python's virtual machine keeps evaluating the original Function.
"""

from __future__ import annotations

import casadi as ca

MAX_C_FUNCTION_INSTRUCTIONS = 1000
"""Operations per generated C function above which :func:`split_sx_function` splits an SX
Function. At -O2, 12,000 operations in one C function compiled about 3x slower than in parts of
1,000 (gcc 12); the values handed from one part to the next cost a load and a store each."""

_NOT_SPLIT = (ca.OP_CALL, ca.OP_PARAMETER)
"""Operations the splitter does not re-create (a Function holding one is left whole)."""


def split_sx_function(f: ca.Function,
                      max_instructions: int = MAX_C_FUNCTION_INSTRUCTIONS) -> ca.Function:
    """``f`` as an MX Function calling SX parts of at most ``max_instructions`` operations.

    Args:
        f: any CasADi Function; only an SX Function longer than ``max_instructions`` (and free of
            calls and free parameters) is split, anything else is returned as it is.
        max_instructions: largest number of operations of one part (>= 1).

    Returns:
        A Function with ``f``'s name, input and output names and sparsity, whose parts are
        ``<name>_part0``, ``<name>_part1``, ... (in the generated C: static functions).
    """
    if max_instructions < 1:
        raise ValueError(f"split_sx_function: max_instructions must be >= 1, "
                         f"got {max_instructions}")
    if not f.is_a("SXFunction") or f.n_instructions() <= max_instructions:
        return f
    n = f.n_instructions()
    ops = [f.instruction_id(k) for k in range(n)]
    ins = [f.instruction_input(k) for k in range(n)]
    if any(op in _NOT_SPLIT for op in ops) or any(len(i) > 2 for i in ins):
        return f
    outs = [f.instruction_output(k) for k in range(n)]
    n_parts = -(-n // max_instructions)
    per_part = -(-n // n_parts)
    part_of = [k // per_part for k in range(n)]
    last = n_parts - 1

    # Pass 1: number every value (work slots are reused), note the part that computes it, the
    # values each operation reads, and the values a later part reads (outputs: the last part).
    slot: dict[int, int] = {}
    value_part: list[int] = []
    reads: list[list[int]] = [[] for _ in range(n)]
    value_of: list[int] = [-1] * n
    handed: list[dict[int, int]] = [{} for _ in range(n_parts)]  # value -> position in v_c
    for k in range(n):
        op, part = ops[k], part_of[k]
        if op == ca.OP_OUTPUT:
            reads[k] = [slot[ins[k][0]]]
        elif op not in (ca.OP_INPUT, ca.OP_CONST):
            reads[k] = [slot[w] for w in ins[k]]
        reader = last if op == ca.OP_OUTPUT else part
        for v in reads[k]:
            d = value_part[v]
            if d < reader and v not in handed[d]:
                handed[d][v] = len(handed[d])
        if op != ca.OP_OUTPUT:
            value_of[k] = len(value_part)
            value_part.append(part)
            slot[outs[k][0]] = value_of[k]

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

        def value(v: int, local=local, earlier=earlier) -> ca.SX:
            if v in local:
                return local[v]
            d = value_part[v]
            return earlier[d][handed[d][v]]

        while k < n and part_of[k] == part:
            op = ops[k]
            if op == ca.OP_OUTPUT:
                outputs.append((outs[k][0], outs[k][1], reads[k][0]))
            elif op == ca.OP_INPUT:
                local[value_of[k]] = sx_in[ins[k][0]].nz[ins[k][1]]
            elif op == ca.OP_CONST:
                local[value_of[k]] = ca.SX(f.instruction_constant(k))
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
