"""Kinds of checks, the headline counts, and the seeds' aggregation on synthetic results."""

from __future__ import annotations

import pytest

from scalf_casadi.report.analysis import KINDS, analyze, headline, headline_text
from scalf_casadi.report import analysis as A


def _c(kind, ok, set_="tuning"):
    return {"kind": kind, "ok": ok, "set": set_}


def test_headline_counts_every_kind_apart_first_kind_first():
    checks = [_c("a", True), _c("a", False), _c("a", None), _c("b", True), _c("c", True),
              _c("c", True), _c("d", False)]
    h = headline(checks)
    assert list(h) == list(KINDS) == ["a", "b", "c", "d"]
    assert h["a"] == {"met": 1, "not_met": 1, "open": 1, "total": 3}
    assert h["c"]["met"] == 2 and h["d"]["not_met"] == 1
    text = headline_text(h)
    assert text.startswith("(a) 1 of 3 met, 1 open; (b) 1 of 1 met")
    assert text.index("(a)") < text.index("(b)") < text.index("(c)") < text.index("(d)")


@pytest.fixture(scope="module")
def summary(fake_results_all, full_plan):
    return analyze(fake_results_all, full_plan)


def test_every_check_has_a_kind_a_set_and_a_column(summary):
    for c in summary["checks"]:
        assert c["kind"] in KINDS and c["set"] and c["column"] in summary["columns"]
    assert set(summary["columns"]) == {"ideal", "realistic", "prototype"}
    # The paper's method's checks are (a), ours (b), the with/without ones (c).
    for c in summary["checks"]:
        if "paper's method" in c["claim"] or "paper's eq. 24" in c["claim"]:
            assert c["kind"] in ("a", "d"), c["claim"]
        if "our method" in c["claim"] or "impulse, ours" in c["claim"]:
            assert c["kind"] in ("b", "d"), c["claim"]
        if "drops with adaptation" in c["claim"]:
            assert c["kind"] == "c"


def test_headline_per_column_sums_its_checks(summary):
    for col, d in summary["columns"].items():
        assert sum(v["total"] for v in d["headline"].values()) == len(d["checks"])
        assert d["headline"]["a"]["total"] > 0


def test_seeds_are_aggregated_median_and_worst(summary):
    # V-C runs 5 seeds in the ideal column: each row's statistics cover 5 values.
    rows = summary["columns"]["ideal"]["sections"]["V-C"]["rows"]
    for r in rows:
        st = r["convergence_error_x_cm"]
        # The wrench rows run the first VC_WRENCH_SEEDS seeds (budget).
        n = 5 if r["method"] == "paper" else 2
        assert st["n"] == n and st["worst"] >= st["median"]
    # The realistic column's V-A: 5 seeds per method.
    va = summary["columns"]["realistic"]["sections"]["V-A"]["methods"]["paper"]
    assert va["error_x_cm"]["n"] == 5


def test_heldout_is_reported_apart(summary):
    ho = summary["columns"]["ideal"]["sections"]["held-out"]
    assert len(ho["com"]["paper"]["cases"]) >= 10
    assert len(ho["payload"]["eq24"]["cases"]) >= 10
    assert all(c["set"] in ("held-out", A.SEEN_SET) for c in ho["checks"])
    # the 0-150 kg draw looked at in development is reported apart from the held-out headline
    assert all(c["set"] == A.SEEN_SET for c in ho["checks"] if "seen in development" in c["claim"])
    assert all(c["set"] == "held-out" for c in ho["checks"] if "fresh draw" in c["claim"])
    assert summary["columns"]["ideal"]["headline_heldout"]["a"]["total"] > 0
