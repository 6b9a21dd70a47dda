"""``controller_sense`` as a pipeline of named stages: wiring, generated C, the doc table."""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from scalf_casadi.config import ControllerConfig
from scalf_casadi.control.controller import CTRL_PARAMS, ESTIMATE, MEMORY
from scalf_casadi.control.params import controller_params, initial_memory
from scalf_casadi.control.sense import (
    DOC,
    TABLE_MARKERS,
    build_sense_function,
    pipeline_doc,
    pipeline_table,
    sense_stages,
    wire_sense_function,
)
from scalf_casadi.estimation.mass_com import MASS_COM
from scalf_casadi.estimation.paper import PAPER_STAGE
from scalf_casadi.estimation.wrench import WRENCH_STAGE
from scalf_casadi.kinematics.robot import load_robot
from scalf_casadi.signals import SENSORS

ROOT = Path(__file__).resolve().parents[2]
ACTUATE_MEMORY = {"swing_lead", "tau_cmd"}   # controller_actuate's own memory fields


@pytest.fixture(scope="module")
def stages():
    return sense_stages(load_robot(), ControllerConfig().height)


def test_every_memory_field_has_one_owner(stages):
    owners = {}
    for st in stages:
        for name in st.memory.names:
            assert name not in owners, f"{name}: {owners.get(name)} and {st.name}"
            owners[name] = st.name
    assert set(owners) | ACTUATE_MEMORY == set(MEMORY.names)


def test_stage_blocks_are_fields_of_the_flat_layouts(stages):
    flat = {f.name: f for f in MEMORY.fields}
    params = {f.name: f for f in CTRL_PARAMS.fields}
    for st in stages:
        for f in (*st.reads.fields, *st.memory.fields):
            assert flat[f.name].size == f.size, (st.name, f.name)
        for f in st.params.fields:
            assert params[f.name].size == f.size, (st.name, f.name)


def test_inputs_are_outputs_of_earlier_stages(stages):
    seen = {"tick.sensors", "tick.command"}
    for st in stages:
        missing = set(st.inputs.names) - seen
        assert not missing, f"{st.name} reads {missing} before they are computed"
        seen |= {f"{st.name}.{n}" for n in st.outputs.names}


def test_both_estimators_return_the_one_estimate_first():
    for st in (PAPER_STAGE, WRENCH_STAGE):
        assert st.outputs.fields[:len(MASS_COM.fields)] == MASS_COM.fields
    names = ESTIMATE.names
    start = names.index(MASS_COM.names[0])
    assert names[start:start + len(MASS_COM.names)] == MASS_COM.names


def test_the_tick_expands_the_wired_stages_bit_for_bit(stages):
    """The wiring calls each stage's named function; the tick's graph is that wiring expanded,
    the same values bit for bit (the shipped parameters; random memory, sensors and command)."""
    robot, height = load_robot(), ControllerConfig().height
    wired = wire_sense_function(robot, height)
    called = {g.name() for g in wired.find_functions()}
    for st in stages:
        assert st.function_name in called, st.function_name
    sense = build_sense_function(robot, height)
    assert sense.name() == "controller_sense" and sense.is_a("SXFunction")
    rng = np.random.default_rng(3)
    cfg = ControllerConfig()
    mem0, params = initial_memory(cfg), controller_params(cfg, robot)
    for trial in range(5):
        sensors = rng.normal(scale=0.3, size=SENSORS.size)
        sensors[0] = 1.0
        args = [mem0 + rng.normal(scale=1e-3 * trial, size=mem0.size), sensors,
                rng.normal(scale=0.3, size=3), params]
        for a, b in zip(wired.call([ca.DM(x) for x in args]),
                        sense.call([ca.DM(x) for x in args])):
            assert np.array_equal(a.full(), b.full(), equal_nan=True)


def test_the_committed_table_matches_the_code():
    doc = (ROOT / DOC).read_text()
    assert TABLE_MARKERS[0] in doc and TABLE_MARKERS[1] in doc
    expected = pipeline_doc(doc, pipeline_table(load_robot(), ControllerConfig().height))
    assert doc == expected, "docs/controller-pipeline.md: run python -m scalf_casadi.control.sense"
