"""Tests of :mod:`tricycle_workbench.design.report`, the report that ``tricycle derive`` prints."""

import json

from tricycle_workbench.core.fileio import dumps_json
from tricycle_workbench.design.report import (
    derive_report,
    report_json,
    report_text,
    same_polynomial,
)


def test_general_law_report_has_the_facts():
    r = derive_report("11")
    assert r["law"] == "general" and r["guide_offset"] == 0
    assert r["poles"] is None  # an irreducible cubic: no closed-form poles
    assert r["char_poly"].render("text") == "s**3 + c*s**2 + (b*v/L)*s + (a*v**2/L)"
    assert set(r["placement_time"]) == {"a", "b", "c"}
    assert "factor_hurwitz_pos" not in r


def test_simple_law_factors_and_has_closed_form_poles():
    r = derive_report("20")
    assert len(r["poles"]) == 3 and set(r["placement_distance"]) == {"a", "b"}
    assert r["factor_hurwitz_neg"][0].startswith("never:")
    # mismatch or a guide offset: no placement formulas
    assert "placement_time" not in derive_report("20", mismatch=True)
    assert "placement_time" not in derive_report("20", guide_offset=0.4)


def test_same_polynomial_and_renderings():
    pair = [derive_report("12"), derive_report("13")]
    assert same_polynomial(pair)
    assert not same_polynomial([derive_report("12"), derive_report("20")])
    text = report_text(pair)
    assert text.endswith("share the same characteristic polynomial.\n")
    assert text.count("Variant (1") == 2
    latex = report_text(pair[:1], "latex")
    assert "\\frac" in latex and "Variants" not in latex and latex.endswith("\n")
    doc = json.loads(dumps_json(report_json("general", "C", pair)))
    assert doc["same_polynomial"] is True and doc["law"] == "general"
    cp = doc["variants"][0]["char_poly"]
    assert cp["latex"] == pair[0]["char_poly"].render("latex")
    assert cp["expr"] == pair[0]["char_poly"].render("text")
