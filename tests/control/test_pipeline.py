"""``controller_sense`` as a pipeline of named stages: wiring, generated C, the doc table."""

from pathlib import Path

import casadi as ca
import pytest

from scalf_casadi.config import ControllerConfig
from scalf_casadi.control.controller import CTRL_PARAMS, ESTIMATE, MEMORY
from scalf_casadi.control.sense import (DOC, TABLE_MARKERS, build_sense_function, pipeline_doc,
                                        pipeline_table, sense_stages)
from scalf_casadi.estimation.mass_com import MASS_COM
from scalf_casadi.estimation.paper import PAPER_STAGE
from scalf_casadi.estimation.wrench import WRENCH_STAGE
from scalf_casadi.kinematics.robot import load_robot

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


def test_stages_are_separate_c_functions(stages, tmp_path):
    f = build_sense_function(load_robot(), ControllerConfig().height)
    gen = ca.CodeGenerator("sense.c")
    gen.add(f)
    gen.generate(str(tmp_path) + "/")
    text = (tmp_path / "sense.c").read_text()
    for st in stages:
        assert f"/* {st.function_name}:(" in text, st.function_name  # one C function each


def test_the_committed_table_matches_the_code():
    doc = (ROOT / DOC).read_text()
    assert TABLE_MARKERS[0] in doc and TABLE_MARKERS[1] in doc
    expected = pipeline_doc(doc, pipeline_table(load_robot(), ControllerConfig().height))
    assert doc == expected, "docs/controller-pipeline.md: run python -m scalf_casadi.control.sense"
