"""Tests of validation.campaign: the campaign engine reproduces recorded per-run metrics.

The fixture ``tests/data/campaign_reference.json`` holds the per-run result dicts (the JSON a
campaign writes per run: whole-scenario metrics, per-leg metrics, flags) of small campaigns
over every embedded scenario, our law and the two peers, for three seeds, computed by the code
of the revision named in the fixture (before the campaign engine was optimised, issue 16).
The current code must reproduce every field present there to 1e-12 (relative and absolute),
under its current name (:data:`RENAMED`: the fixture's ``settling_distance_m`` is the distance
to the first 10 % crossing, now ``transient_end_distance_m``).

Regenerate (only when a change of results is intended and reviewed) with the code to record::

    python tests/test_campaign_equality.py --record tests/data/campaign_reference.json REV

run from outside the repository with that code first on ``sys.path`` (see
``tests/data/README.md``).

Also here, since it decides which random streams a default campaign uses: the default batch
size (:func:`validation.campaign.default_batch_size`) against a brute-force makespan search,
and the batch size a resumed campaign reads back from its ``campaign.json``.
"""

import json
import math
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.validation import campaign as C

FIXTURE = Path(__file__).parent / "data" / "campaign_reference.json"
SCENARIOS = ("paper-track", "lab-tour", "pallet-pick", "reverse-docking")
CONTROLLERS = ("law", "pure-pursuit", "stanley")
SEEDS = (0, 1, 7)
TOL = 1e-12
#: Fixture field name -> current name (metrics renamed since the fixture was recorded).
RENAMED = {"settling_distance_m": "transient_end_distance_m"}


def _specs():
    """The recorded campaigns: seed 0 has two batches (runs 0-1 and 2), the others one."""
    out = []
    for seed in SEEDS:
        runs = 3 if seed == 0 else 2
        for scenario in SCENARIOS:
            out.append(
                C.CampaignSpec(
                    scenario=scenario, controllers=CONTROLLERS, runs=runs, seed=seed, batch_size=2
                )
            )
    return out


def _key(spec):
    return f"{spec.scenario}/seed{spec.seed}/runs{spec.runs}/batch{spec.batch_size}"


def _campaign(spec):
    res = C.run_campaign(spec, progress=False)
    return {c: [res.results[c][i] for i in range(spec.runs)] for c in spec.controllers}


def _same(want, got, where):
    """Every field of ``want`` is in ``got`` and equal (floats to ``TOL``); mismatches listed."""
    if isinstance(want, dict):
        if not isinstance(got, dict):
            return [f"{where}: got {type(got).__name__}, expected a dict"]
        bad = []
        for k0, v in want.items():
            k = RENAMED.get(k0, k0)
            if k not in got:
                bad.append(f"{where}.{k}: missing")
            else:
                bad += _same(v, got[k], f"{where}.{k}")
        return bad
    if isinstance(want, list):
        if not isinstance(got, list | tuple) or len(got) != len(want):
            return [f"{where}: got {got!r}, expected {want!r}"]
        return [m for j, (a, b) in enumerate(zip(want, got, strict=True)) for m in
                _same(a, b, f"{where}[{j}]")]  # fmt: skip
    if isinstance(want, bool) or want is None or isinstance(want, str):
        return [] if got == want else [f"{where}: got {got!r}, expected {want!r}"]
    a, b = float(want), float(got)
    if math.isnan(a) and math.isnan(b):
        return []
    if a == b or abs(a - b) <= TOL * max(1.0, abs(a), abs(b)):
        return []
    return [f"{where}: got {b!r}, expected {a!r}"]


@pytest.fixture(scope="module")
def reference():
    return json.loads(FIXTURE.read_text())


@pytest.mark.parametrize("spec", _specs(), ids=_key)
def test_campaign_reproduces_the_recorded_per_run_results(spec, reference):
    want = reference["campaigns"][_key(spec)]
    got = json.loads(json.dumps(_campaign(spec)))  # as the per-run files hold it
    bad = _same(want, got, _key(spec))
    assert not bad, "\n".join(bad[:20])


def test_the_fixture_covers_every_scenario_controller_and_seed(reference):
    keys = set(reference["campaigns"])
    assert keys == {_key(s) for s in _specs()}
    for campaign in reference["campaigns"].values():
        assert set(campaign) == set(CONTROLLERS)


def _makespan(runs, size, workers, controllers, fixed):
    """Greedy list schedule of the campaign's batches (each costs fixed + its runs)."""
    loads = [0.0] * workers
    for _ in range(controllers):
        for lo in range(0, runs, size):
            k = loads.index(min(loads))
            loads[k] += fixed + min(size, runs - lo)
    return max(loads)


@settings(max_examples=200, deadline=None)
@given(
    runs=st.integers(1, 400),
    workers=st.integers(1, 8),
    controllers=st.integers(1, 3),
    steps=st.sampled_from([0.0, 1300.0, 2e5]),
)
def test_default_batch_size_is_within_its_model_of_the_best_batch_size(
    runs, workers, controllers, steps
):
    got = C.default_batch_size(runs, workers, controllers, steps)
    cap = runs if steps == 0 else max(1, min(runs, int(C.MAX_BATCH_STEPS // steps)))
    assert 1 <= got <= cap
    fixed = C._FIXED_COST_RUNS
    best = min(_makespan(runs, b, workers, controllers, fixed) for b in range(1, cap + 1))
    # every size is tried up to 2,000 runs: the default is the schedule's optimum (the issue
    # asks for 1.1x of the best hand-picked size)
    assert _makespan(runs, got, workers, controllers, fixed) <= best + 1e-9


def test_default_batch_size_examples():
    # 1,000 runs on 2 workers: one batch per worker; 4 workers: four batches
    assert C.default_batch_size(1000, 2) == 500
    assert C.default_batch_size(1000, 4) == 250
    assert C.default_batch_size(1000, 1) == 1000
    # three controllers on 2 workers: six batches keep both busy
    assert C.default_batch_size(1000, 2, 3) == 500
    # the memory bound: at most MAX_BATCH_STEPS run-steps per batch
    assert C.default_batch_size(1000, 1, 1, 1e6) * 1e6 <= C.MAX_BATCH_STEPS


def test_recorded_batch_size(tmp_path):
    assert C.recorded_batch_size(tmp_path) is None
    (tmp_path / "campaign.json").write_text(
        json.dumps({"schema": "tricycle-campaign/1", "batch_size": 7})
    )
    assert C.recorded_batch_size(tmp_path) == 7
    (tmp_path / "campaign.json").write_text(
        json.dumps({"schema": "tricycle-campaign/1", "batch_size": "7"})
    )
    with pytest.raises(TricycleInputError, match="batch_size"):
        C.recorded_batch_size(tmp_path)


def _record(path, revision):
    """Write the fixture with the code importable now (see the module docstring)."""
    data = {
        "note": "per-run results of tests/test_campaign_equality.py's campaigns",
        "revision": revision,
        "code": C.__file__,
        "campaigns": {_key(s): _campaign(s) for s in _specs()},
    }
    Path(path).write_text(json.dumps(data, separators=(",", ":")) + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 4 or sys.argv[1] != "--record":
        sys.exit("usage: test_campaign_equality.py --record FIXTURE.json REVISION")
    _record(sys.argv[2], sys.argv[3])
