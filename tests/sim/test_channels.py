"""The log channels derive from the layouts of the loop's signals (sim/channels.py)."""

from __future__ import annotations

import numpy as np

from scalf_casadi.control.controller import ESTIMATE
from scalf_casadi.signals import TRUTH, TRUTH_EXTRA
from scalf_casadi.sim import log as log_module
from scalf_casadi.sim.channels import (CHANNELS, COLUMNS, ESTIMATE_CHANNELS, EXTRA_CHANNELS,
                                       ROW, ROW_BLOCKS, TRUTH_NOT_LOGGED)
from scalf_casadi.sim.log import RunLog


def test_every_channel_is_a_field_of_a_layout_and_documented():
    start = {name: ROW.slice(name).start for name, _ in ROW_BLOCKS}
    for ch, (f, n) in ESTIMATE_CHANNELS.items():
        s = ESTIMATE.slice(f)
        assert COLUMNS[ch] == (start["estimate"] + s.start,
                               start["estimate"] + s.start + (n or s.stop - s.start))
    for f in TRUTH.fields:
        if f.name not in TRUTH_NOT_LOGGED:
            s = TRUTH.slice(f.name)
            assert COLUMNS[f"truth_{f.name}"] == (start["truth"] + s.start, start["truth"] + s.stop)
    for ch, f in EXTRA_CHANNELS.items():
        s = TRUTH_EXTRA.slice(f)
        assert COLUMNS[ch] == (start["extra"] + s.start, start["extra"] + s.stop)
    doc = log_module.__doc__
    for ch, shape in CHANNELS.items():
        line = next(ln for ln in doc.splitlines() if ln.split()[:1] == [ch])
        written = line[len(ch):].split(")")[0].strip() + ")"
        assert written == ("(N,)" if not shape else f"(N, {', '.join(map(str, shape))})"), ch


def test_a_new_log_is_one_table_and_its_channels_are_views():
    log = RunLog(capacity=5)
    assert log.table.shape == (5, ROW.size)
    for name, v in log.data.items():
        assert np.shares_memory(v, log.table), name
        assert v.shape == (5, *CHANNELS[name])
    row = np.arange(ROW.size, dtype=float)
    log.table[2] = row
    a, b = COLUMNS["force_cmd_W"]
    np.testing.assert_array_equal(log.data["force_cmd_W"][2].ravel(), row[a:b])
