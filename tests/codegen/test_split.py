"""Long SX Functions written as several C functions (codegen/split.py): the same operations,
bit for bit, on CasADi's virtual machine (cheap: no compiler)."""

from __future__ import annotations

import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from scalf_casadi.codegen.build import generate_c
from scalf_casadi.codegen.split import SPLIT_ABOVE_INSTRUCTIONS, split_sx_function
from scalf_casadi.config import load_scenario
from scalf_casadi.control.controller import Controller, ControllerProblem


def _outputs(f: ca.Function, args) -> list[np.ndarray]:
    return [np.asarray(ca.densify(o)) for o in f.call([ca.DM(a) for a in args])]


def _assert_identical(f: ca.Function, g: ca.Function, args) -> None:
    for i, (a, b) in enumerate(zip(_outputs(f, args), _outputs(g, args))):
        assert np.array_equal(a, b, equal_nan=True), f"{f.name()}: output {f.name_out(i)}"


def _toy() -> ca.Function:
    """Every kind of operation the controller uses: inputs read late, constants, a branch,
    outputs written early and out of order, a sparse output."""
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y", 2)
    a = ca.sin(x[0]) * y[1] + 3.0
    b = ca.if_else(x[2] > 0, a * x[1], 2.0 * y[0])
    c = ca.fmax(ca.floor(b / (1 + x[0] ** 2)), ca.atan2(a, y[0])) - ca.sqrt(ca.fabs(a))
    sparse = ca.SX(3, 2)
    sparse[0, 1], sparse[2, 0] = c * b, a - c
    return ca.Function("toy", [x, y], [ca.vertcat(c, a), sparse, b], ["x", "y"],
                       ["out", "sparse", "b"])


@pytest.mark.parametrize("max_instructions", [1, 3, 7, 1000])
def test_a_split_function_equals_the_original_bit_for_bit(max_instructions):
    f = _toy()
    g = split_sx_function(f, max_instructions, above=0)
    assert g.name() == f.name() and g.name_in() == f.name_in()
    assert g.name_out() == f.name_out()
    assert all(g.sparsity_out(i) == f.sparsity_out(i) for i in range(f.n_out()))
    if max_instructions < f.n_instructions():
        assert g.is_a("MXFunction")
        names = [h.name() for h in g.find_functions()]
        # (a part whose values nobody reads, e.g. only output copies, drops out of the graph)
        assert len(names) >= 2 and all(re.fullmatch(r"toy_part\d+", n) for n in names)
    else:
        assert g is f
    rng = np.random.default_rng(0)
    for _ in range(20):
        _assert_identical(f, g, [rng.normal(size=3), rng.normal(size=2)])


@pytest.fixture(scope="module")
def controller():
    cfg = load_scenario("trot-forward")
    return Controller(ControllerProblem.from_config(cfg.controller), backend="casadi")


def test_the_controller_functions_split_bit_for_bit(controller):
    sense = controller.functions[0]
    assert sense.name() == "controller_sense"
    assert sense.n_instructions() > SPLIT_ABOVE_INSTRUCTIONS  # split by generate_c
    rng = np.random.default_rng(1)
    for f in controller.functions:
        g = split_sx_function(f, above=0)
        base = [controller.mem, None, np.zeros(3), controller.params]
        for trial in range(5):
            args = [rng.normal(scale=0.1 * trial, size=f.sparsity_in(i).shape)
                    for i in range(f.n_in())]
            if f is sense:  # the real memory and parameters, perturbed sensors
                args = [a if a is not None else args[i] for i, a in enumerate(base)]
            _assert_identical(f, g, args)


def test_generated_c_holds_the_parts(tmp_path: Path):
    c_file, h_file = generate_c("toy_split", [split_sx_function(_toy(), 4, above=0)], tmp_path)
    text = c_file.read_text()
    assert "int toy(const casadi_real** arg" in text and h_file.is_file()
    assert text.count("static int casadi_f") >= 3
